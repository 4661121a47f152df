// The one flags parser of every subcommand: CLI11 underneath, so that `--flag value`,
// `--flag=value`, `-h`/`--help`, an unknown flag, a missing value and a bad number behave the
// same in every command. A usage error prints "campos COMMAND: MESSAGE" and "Try 'campos COMMAND
// --help'." on stderr and exits 2; the message names the flag. Each command keeps its own help
// text (its usage, which documents formats and exit codes), printed on stdout for --help.
#pragma once

#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/status.hpp"

namespace CLI {  // only flags.cpp includes CLI11, a large header
class App;
class Option;
}  // namespace CLI

namespace campos::server::cli {

// "campos COMMAND: MESSAGE" and "Try 'campos COMMAND --help'." on stderr; returns 2, the exit code
// of a usage error. `command` as it is typed after "campos": "detect", "eval mot".
int UsageError(const std::string& command, const std::string& message);

// One command's flags. Declare each, then Parse. `names` are CLI11's ("--grey,--gray"); the first
// is the one messages name. `rule` ends the sentence "NAME RULE" said when the value is missing
// or refused ("needs 1 to 64", "must be above 0"). A flag given twice takes its last value, as
// every command did before. Lives on the stack of a command's Run function; not thread-safe.
class Flags {
 public:
  Flags(std::string command, std::string usage);
  ~Flags();
  Flags(const Flags&) = delete;
  Flags& operator=(const Flags&) = delete;

  // --name TEXT; with empty_ok false an empty TEXT is refused.
  void Text(const std::string& names, const std::string& rule, std::string* into,
            bool empty_ok = true);
  // --name N: the whole text a number (std::from_chars: no spaces, no hex, no "inf"), finite,
  // and ok(N) when ok is set.
  void Number(const std::string& names, const std::string& rule, int* into,
              std::function<bool(int)> ok = {});
  void Number(const std::string& names, const std::string& rule, long* into,
              std::function<bool(long)> ok = {});
  void Number(const std::string& names, const std::string& rule, double* into,
              std::function<bool(double)> ok = {});
  // --name VALUE turned into something by `apply`, which returns false when VALUE is not one.
  void Value(const std::string& names, const std::string& rule,
             std::function<bool(const std::string&)> apply);
  // --name, or --name VALUE: without a value (the end, or another flag next) it is `implicit`.
  void OptionalValue(const std::string& names, const std::string& rule, const std::string& implicit,
                     std::function<bool(const std::string&)> apply);
  // --name alone: *into becomes true (--name=false: false).
  void Switch(const std::string& names, bool* into);
  // The arguments that are not flags, in order; without this call any is a usage error.
  void Positionals(const std::string& name, std::vector<std::string>* into);

  // Parses `args` (those after the command's name). Ok(true) when help was asked for: the rest
  // is not checked then. kInvalidArgument with a message naming the flag or argument at fault.
  engine::Result<bool> Parse(const std::vector<std::string>& args);
  // Parse, then print: the help on stdout (returns 0), or the usage error (returns 2). nullopt:
  // parsed, run the command.
  std::optional<int> ParseOrExit(const std::vector<std::string>& args);

  // Whether the flag was on the command line (its first name).
  bool Given(const std::string& name) const;
  const std::string& usage() const { return usage_; }
  int UsageError(const std::string& message) const { return cli::UsageError(command_, message); }

 private:
  struct Entry {
    std::string name;  // the first of the names, for messages
    std::string rule;
    std::string text;  // what CLI11 parsed
    std::function<bool(const std::string&)> apply;
    CLI::Option* option = nullptr;
  };
  Entry& Add(const std::string& names, const std::string& rule,
             std::function<bool(const std::string&)> apply);
  const Entry* Find(const std::string& name) const;

  std::string command_;
  std::string usage_;
  std::unique_ptr<CLI::App> app_;
  std::deque<Entry> entries_;  // a deque: CLI11 holds pointers to each entry's text
};

}  // namespace campos::server::cli

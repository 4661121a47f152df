// Every command parses its flags with the one parser (server/cli/flags.hpp): the same malformed
// input gives the same exit code, 2, and a message in the same form naming the flag, whichever
// command it is given to; `--flag=value` and `--flag value` are one; --help prints the command's
// own help. The commands run in this process: each case fails at its flags, before any work.
#include "server/cli/flags.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/cli/cli.hpp"

namespace campos::server::cli {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

struct Outcome {
  int code = -1;
  std::string out;
  std::string err;
};

Outcome RunCommand(const std::vector<std::string>& args) {
  Outcome o;
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  o.code = RunCli(args);
  o.err = ::testing::internal::GetCapturedStderr();
  o.out = ::testing::internal::GetCapturedStdout();
  return o;
}

struct Command {
  std::vector<std::string> prefix;  // the command, and what it needs to reach the flag checked
  std::string name;                 // as its messages name it: "eval mot"
  std::string number;               // a flag taking a number ("": none)
  std::string value;                // a flag taking a value
};

std::vector<Command> Commands() {
  return {
      {{"serve"}, "serve", "--threads", "--db"},
      {{"detect"}, "detect", "--threads", "--out"},
      {{"track"}, "track", "--min-hits", "--detections"},
      {{"eval", "mot"}, "eval mot", "--iou", "--gt"},
      {{"eval", "ground"}, "eval ground", "--radius", "--pred"},
      {{"fuse"}, "fuse", "--fps", "--site"},
      {{"simulate"}, "simulate", "--fps", "--out"},
      {{"calibrate", "points", "--image-size", "640x480", "--correspondences", "c.csv"},
       "calibrate points",
       "--threshold",
       "--intrinsics"},
      {{"calibrate", "vanishing", "--lines", "l.json"},
       "calibrate vanishing",
       "--image-size",
       "--out"},
      {{"calibrate", "chessboard"}, "calibrate chessboard", "--square", "--board"},
      {{"calibration", "import"}, "calibration import", "--ground-z", "--tsai"},
      {{"project"}, "project", "", "--calibration"},
      {{"health"}, "health", "--timeout", "--url"},
      {{"backup"}, "backup", "", "--db"},
  };
}

std::vector<std::string> With(std::vector<std::string> args, std::vector<std::string> more) {
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

// "campos COMMAND: ...", then how to get the help: the one form of a usage error.
void ExpectUsageError(const Outcome& o, const Command& c, const std::string& flag,
                      const std::string& what) {
  EXPECT_EQ(o.code, 2) << what << ": " << o.err;
  EXPECT_THAT(o.err, StartsWith("campos " + c.name + ": ")) << what;
  EXPECT_THAT(o.err, HasSubstr(flag)) << what;
  EXPECT_THAT(o.err, HasSubstr("Try 'campos " + c.name + " --help'.")) << what;
  EXPECT_EQ(o.out, "") << what;
}

TEST(Flags, AnUnknownFlagIsTheSameUsageErrorInEveryCommand) {
  for (const Command& c : Commands()) {
    const Outcome o = RunCommand(With(c.prefix, {"--no-such-flag", "1"}));
    ExpectUsageError(o, c, "unknown option '--no-such-flag'", c.name);
  }
}

TEST(Flags, AMissingValueIsTheSameUsageErrorInEveryCommand) {
  for (const Command& c : Commands()) {
    const Outcome o = RunCommand(With(c.prefix, {c.value}));
    ExpectUsageError(o, c, c.value, c.name);
  }
}

TEST(Flags, ABadNumberIsTheSameUsageErrorInEitherForm) {
  for (const Command& c : Commands()) {
    if (c.number.empty()) continue;
    const Outcome apart = RunCommand(With(c.prefix, {c.number, "12abc"}));
    ExpectUsageError(apart, c, c.number, c.name);
    const Outcome joined = RunCommand(With(c.prefix, {c.number + "=12abc"}));
    EXPECT_EQ(joined.code, apart.code) << c.name;
    EXPECT_EQ(joined.err, apart.err) << c.name;
  }
}

TEST(Flags, HelpPrintsTheCommandsOwnHelp) {
  for (const Command& c : Commands()) {
    const Outcome o = RunCommand(With(c.prefix, {"--help"}));
    EXPECT_EQ(o.code, 0) << c.name << ": " << o.err;
    EXPECT_THAT(o.out, StartsWith("Usage: campos " + c.prefix[0])) << c.name;
    EXPECT_THAT(o.out, HasSubstr(c.value)) << c.name;
    EXPECT_EQ(o.err, "") << c.name;
  }
}

// The parser alone: a value in either form, a switch, positionals, the last of a repeated flag.
TEST(Flags, TakesBothFormsSwitchesAndPositionals) {
  std::string out;
  long n = 0;
  bool on = false;
  std::vector<std::string> rest;
  Flags flags("test", "Usage: campos test\n");
  flags.Text("--out", "needs a file", &out);
  flags.Number("--n", "needs 1 to 9", &n, [](long v) { return v >= 1 && v <= 9; });
  flags.Switch("--on", &on);
  flags.Positionals("FILE", &rest);
  auto r = flags.Parse({"a", "--out=x.txt", "--n", "3", "b", "--on", "--n=4"});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_FALSE(*r);
  EXPECT_EQ(out, "x.txt");
  EXPECT_EQ(n, 4);
  EXPECT_TRUE(on);
  EXPECT_EQ(rest, (std::vector<std::string>{"a", "b"}));
  EXPECT_TRUE(flags.Given("--out"));

  Flags range("test", "");
  range.Number("--n", "needs 1 to 9", &n, [](long v) { return v >= 1 && v <= 9; });
  EXPECT_EQ(range.Parse({"--n", "10"}).status().message(), "--n needs 1 to 9");
  Flags help("test", "");
  auto asked = help.Parse({"--help", "--nonsense"});
  ASSERT_TRUE(asked.ok());
  EXPECT_TRUE(*asked);
}

}  // namespace
}  // namespace campos::server::cli

#include "server/cli/flags.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <set>

#include <CLI/CLI.hpp>

namespace campos::server::cli {
namespace {

template <typename T>
bool ParseWhole(const std::string& text, T* out) {
  T v{};
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size()) return false;
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(v)) return false;
  }
  *out = v;
  return true;
}

template <typename T>
std::function<bool(const std::string&)> NumberInto(T* into, std::function<bool(T)> ok) {
  return [into, ok = std::move(ok)](const std::string& text) {
    T v{};
    if (!ParseWhole(text, &v) || (ok && !ok(v))) return false;
    *into = v;
    return true;
  };
}

}  // namespace

int UsageError(const std::string& command, const std::string& message) {
  std::fprintf(stderr, "campos %s: %s\nTry 'campos %s --help'.\n", command.c_str(), message.c_str(),
               command.c_str());
  return 2;
}

Flags::Flags(std::string command, std::string usage)
    : command_(std::move(command)),
      usage_(std::move(usage)),
      app_(std::make_unique<CLI::App>("", "campos " + command_)) {
  app_->set_help_flag("-h,--help", "show this help");
  // Unknown arguments are kept, not thrown, so that the message is ours (naming the argument).
  app_->allow_extras();
  app_->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
}

Flags::~Flags() = default;

Flags::Entry& Flags::Add(const std::string& names, const std::string& rule,
                         std::function<bool(const std::string&)> apply) {
  Entry& e = entries_.emplace_back();
  e.name = names.substr(0, names.find(','));
  e.rule = rule;
  e.apply = std::move(apply);
  e.option = app_->add_option(names, e.text);
  return e;
}

void Flags::Text(const std::string& names, const std::string& rule, std::string* into,
                 bool empty_ok) {
  Add(names, rule, [into, empty_ok](const std::string& text) {
    if (!empty_ok && text.empty()) return false;
    *into = text;
    return true;
  });
}

void Flags::Number(const std::string& names, const std::string& rule, int* into,
                   std::function<bool(int)> ok) {
  Add(names, rule, NumberInto(into, std::move(ok)));
}

void Flags::Number(const std::string& names, const std::string& rule, long* into,
                   std::function<bool(long)> ok) {
  Add(names, rule, NumberInto(into, std::move(ok)));
}

void Flags::Number(const std::string& names, const std::string& rule, double* into,
                   std::function<bool(double)> ok) {
  Add(names, rule, NumberInto(into, std::move(ok)));
}

void Flags::Value(const std::string& names, const std::string& rule,
                  std::function<bool(const std::string&)> apply) {
  Add(names, rule, std::move(apply));
}

void Flags::OptionalValue(const std::string& names, const std::string& rule,
                          const std::string& implicit,
                          std::function<bool(const std::string&)> apply) {
  Add(names, rule, std::move(apply)).option->expected(0, 1)->default_str(implicit);
}

void Flags::Switch(const std::string& names, bool* into) {
  Entry& e = entries_.emplace_back();
  e.name = names.substr(0, names.find(','));
  e.option = app_->add_flag(names, *into);
}

void Flags::Positionals(const std::string& name, std::vector<std::string>* into) {
  app_->add_option(name, *into);
}

const Flags::Entry* Flags::Find(const std::string& name) const {
  for (const Entry& e : entries_) {
    if (e.name == name || (e.option != nullptr && e.option->check_name(name))) return &e;
  }
  return nullptr;
}

engine::Result<bool> Flags::Parse(const std::vector<std::string>& args) {
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them backwards
  try {
    app_->parse(reversed);
  } catch (const CLI::CallForHelp&) {
    return true;
  } catch (const CLI::ArgumentMismatch& e) {
    // "NAME: 1 required TEXT missing": the flag ended the command line without its value.
    const std::string what = e.what();
    const Entry* entry = Find(what.substr(0, what.find(':')));
    if (entry != nullptr) return engine::InvalidArgument(entry->name + " " + entry->rule);
    return engine::InvalidArgument(what);
  } catch (const CLI::ParseError& e) {
    return engine::InvalidArgument(e.what());
  }
  for (const std::string& extra : app_->remaining()) {
    if (extra.size() > 1 && extra[0] == '-') {
      return engine::InvalidArgument("unexpected argument '" + extra + "' (unknown option '" +
                                     extra + "')");
    }
    return engine::InvalidArgument("unexpected argument '" + extra + "'");
  }
  // The values, in the order they were given: the first refused is the one reported.
  std::set<const CLI::Option*> done;
  for (const CLI::Option* option : app_->parse_order()) {
    if (!done.insert(option).second) continue;
    for (const Entry& e : entries_) {
      if (e.option != option || !e.apply) continue;
      if (!e.apply(e.text)) return engine::InvalidArgument(e.name + " " + e.rule);
    }
  }
  return false;
}

std::optional<int> Flags::ParseOrExit(const std::vector<std::string>& args) {
  engine::Result<bool> help = Parse(args);
  if (!help.ok()) return UsageError(help.status().message());
  if (*help) {
    std::fputs(usage_.c_str(), stdout);
    return 0;
  }
  return std::nullopt;
}

bool Flags::Given(const std::string& name) const {
  const Entry* e = Find(name);
  return e != nullptr && e->option->count() > 0;
}

}  // namespace campos::server::cli

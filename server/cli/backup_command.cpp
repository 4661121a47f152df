#include "server/cli/backup_command.hpp"

#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include "server/cli/config.hpp"
#include "server/cli/flags.hpp"
#include "server/store/backup.hpp"

namespace campos::server::cli {
namespace {

constexpr char kUsage[] =
    "Usage: campos backup OUT [--db PATH]\n\n"
    "Copies the database to OUT while 'campos serve' may be running and writing (SQLite's online\n"
    "backup: a consistent snapshot), checks the copy with PRAGMA integrity_check, and only then\n"
    "gives it the name OUT. OUT must not exist. To restore, stop campos and put the copy in the\n"
    "database's place (removing the old file's -wal and -shm files).\n\n"
    "Options:\n"
    "  --db PATH   the database (default: as 'campos serve' finds it: CAMPOS_DB or CAMPOS_CONFIG,\n"
    "              else ./campos.db)\n"
    "  -h, --help  show this help\n";

int Fail(const std::string& message, const std::filesystem::path& partial) {
  std::error_code ignored;
  std::filesystem::remove(partial, ignored);
  std::fprintf(stderr, "campos backup: %s\n", message.c_str());
  return 1;
}

}  // namespace

int RunBackup(const std::vector<std::string>& args) {
  std::vector<std::string> outs;
  std::string db_path;
  Flags flags("backup", kUsage);
  flags.Text("--db", "needs a path", &db_path, /*empty_ok=*/false);
  flags.Positionals("OUT", &outs);
  if (auto exit = flags.ParseOrExit(args)) return *exit;
  if (outs.size() > 1) return flags.UsageError("unexpected argument '" + outs[1] + "'");
  if (outs.empty()) return flags.UsageError("where to? (OUT is required)");
  const std::string& out = outs.front();
  if (db_path.empty()) {
    auto config = ResolveServeConfig(ConfigInputs{{}, ProcessEnvironment(), ReadTextFile});
    if (!config.ok()) {
      std::fprintf(stderr, "campos backup: %s\n", config.status().message().c_str());
      return 2;
    }
    db_path = config->config.db_path;
  }

  namespace fs = std::filesystem;
  const fs::path target(out);
  const fs::path partial = fs::path(out + ".partial");
  std::error_code ec;
  if (fs::exists(target, ec) || fs::exists(partial, ec)) {
    std::fprintf(stderr, "campos backup: '%s' (or its .partial) exists already; not overwriting\n",
                 out.c_str());
    return 1;
  }
  if (!fs::exists(db_path, ec)) {
    std::fprintf(stderr, "campos backup: no database at '%s'\n", db_path.c_str());
    return 1;
  }

  auto copied = store::BackupDatabase(db_path, partial.string());
  if (!copied.ok()) return Fail(copied.status().message(), partial);
  std::fprintf(stderr, "campos backup: %s: %d pages copied from %s, integrity ok\n", out.c_str(),
               copied->pages, db_path.c_str());
  // A hard link never replaces a file that appeared meanwhile, as a rename would.
  fs::create_hard_link(partial, target, ec);
  if (ec) return Fail("cannot name the copy '" + out + "': " + ec.message(), partial);
  fs::remove(partial, ec);
  std::printf("%s\n", out.c_str());
  return 0;
}

}  // namespace campos::server::cli

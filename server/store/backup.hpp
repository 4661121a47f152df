// A consistent copy of a live database, taken with SQLite's online backup API while `campos serve`
// may be reading and writing it (the `campos backup` command).
// Thread-safe: each call opens its own two connections (the database, read-only, and the copy)
// and closes them before it returns.
#pragma once

#include <string>

#include "engine/status.hpp"

namespace campos::server::store {

struct BackupSummary {
  int pages = 0;  // database pages copied
};

// Copies the database at `db_path` into a new file `copy_path`, checks the copy with PRAGMA
// integrity_check, and closes it. The copy is taken a few pages at a time, so that the service's
// writers wait only briefly; a write in between makes SQLite start again, and after ten minutes of
// that it gives up. On failure `copy_path` may be left partly written: the caller removes it (it
// names it so that a half copy is never taken for a backup).
engine::Result<BackupSummary> BackupDatabase(const std::string& db_path,
                                             const std::string& copy_path);

}  // namespace campos::server::store

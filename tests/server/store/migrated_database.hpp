// A database file brought to this build's schema, for the store tests, with the mutex that the
// stores sharing its connection hold (as server/serve.cpp gives them one).
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "engine/thread_annotations.hpp"
#include "server/store/migrations.hpp"
#include "server/store/sqlite.hpp"

namespace campos::server::store {

struct MigratedDatabase {
  std::unique_ptr<Database> db;  // null when the file could not be opened
  Mutex mutex;
};

// Opens (or creates) `path` and applies BuiltinMigrations, with a test failure when either fails.
inline std::unique_ptr<MigratedDatabase> OpenMigrated(const std::string& path) {
  auto out = std::make_unique<MigratedDatabase>();
  auto db = Database::Open(path);
  EXPECT_TRUE(db.ok()) << db.status().message();
  if (!db.ok()) return out;
  out->db = std::move(db).value();
  auto migrated = ApplyMigrations(out->db.get(), BuiltinMigrations());
  EXPECT_TRUE(migrated.ok()) << migrated.status().message();
  return out;
}

}  // namespace campos::server::store

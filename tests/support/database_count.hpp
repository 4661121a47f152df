// One count through the server's own connection (server/sqlite.hpp), for the store tests.
// Not thread-safe beyond what Database is.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "server/store/sqlite.hpp"

namespace campos::testing {

// The first column of the first row of `sql` (a count), with a test failure when it fails.
inline int CountRows(server::store::Database* db, const std::string& sql) {
  auto stmt = db->Prepare(sql);
  EXPECT_TRUE(stmt.ok()) << stmt.status().message();
  if (!stmt.ok()) return -1;
  auto row = stmt->Step();
  EXPECT_TRUE(row.ok() && *row) << sql;
  return static_cast<int>(stmt->ColumnInt(0));
}

}  // namespace campos::testing

// TrackRepository on SQLite: reads the tables of migrations/0003_tracks.sql, which the
// TrackWriter (server/store/track_writer.hpp) fills through its own connection.
// Thread-safe: it uses the shared connection only under the shared mutex, as SqliteCameraStore.
#pragma once

#include "engine/thread_annotations.hpp"

#include "api/track_repository.hpp"
#include "server/store/sqlite.hpp"

namespace campos::server::store {

class SqliteTrackStore final : public api::TrackRepository {
 public:
  // `db` is migrated and outlives the store; the store uses it only under `db_mutex`, and so must
  // every other user of `db`.
  SqliteTrackStore(Database* db, Mutex* db_mutex) : db_(db), mutex_(db_mutex) {}

  engine::Result<api::TrackPage> List(const api::TrackQuery& query) override;
  engine::Result<api::TrackDetail> Get(std::int64_t id, std::optional<std::int64_t> from_ms,
                                       std::optional<std::int64_t> to_ms, int max_points) override;
  engine::Result<api::PointsPage> Points(const api::PointsQuery& query) override;

 private:
  Database* const db_ PT_GUARDED_BY(mutex_);
  Mutex* const mutex_;
};

}  // namespace campos::server::store

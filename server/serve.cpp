#include "server/serve.hpp"

#include <cstdio>
#include <mutex>

#include "api/api.hpp"
#include "engine/version.hpp"
#include "server/camera_store.hpp"
#include "server/config.hpp"
#include "server/http_server.hpp"
#include "server/log.hpp"
#include "server/migrations.hpp"
#include "server/sqlite.hpp"

namespace campos::server {

int RunServe(const std::vector<std::string>& args) {
  ConfigInputs inputs{args, ProcessEnvironment(), ReadTextFile};
  engine::Result<ServeCommandLine> command = ResolveServeConfig(inputs);
  if (!command.ok()) {
    std::fprintf(stderr, "campos serve: %s\nTry 'campos serve --help'.\n",
                 command.status().message().c_str());
    return 2;
  }
  if (command->help) {
    std::fputs(ServeUsage().c_str(), stdout);
    return 0;
  }
  const ServeConfig& config = command->config;
  Logger logger(config.log_level);
  logger.Info("starting",
              {{"version", engine::kVersion},
               {"db", config.db_path},
               {"listen", config.listen_host + ":" + std::to_string(config.listen_port)},
               {"threads", config.threads}});

  auto fail = [&logger](const std::string& event, const engine::Status& status) {
    logger.Error(event,
                 {{"error", status.message()}, {"code", engine::StatusCodeName(status.code())}});
    std::fprintf(stderr, "campos serve: %s\n", status.message().c_str());
    return 1;
  };

  engine::Result<std::unique_ptr<Database>> db = Database::Open(config.db_path);
  if (!db.ok()) return fail("database_open_failed", db.status());
  engine::Result<MigrationSummary> migrated = ApplyMigrations(db->get(), BuiltinMigrations());
  if (!migrated.ok()) return fail("database_migration_failed", migrated.status());
  logger.Info("database_ready", {{"path", config.db_path},
                                 {"schema_from", migrated->from_version},
                                 {"schema_to", migrated->to_version},
                                 {"applied", migrated->applied}});

  std::mutex db_mutex;
  SqliteCameraStore cameras(db->get(), &db_mutex);
  Database* database = db->get();
  api::ReadinessCheck readiness = [database, &db_mutex]() -> engine::Status {
    std::lock_guard lock(db_mutex);
    engine::Result<int> version = SchemaVersion(database);
    if (!version.ok()) return version.status();
    if (*version != BuiltinMigrations().back().version) {
      return engine::FailedPrecondition("database schema is at " + std::to_string(*version));
    }
    return engine::Status::Ok();
  };
  api::Api api(&cameras, readiness, api::ApiOptions{config.api_token});

  HttpServerOptions http;
  http.host = config.listen_host;
  http.port = config.listen_port;
  http.threads = config.threads;
  http.server_header = std::string("campos/") + engine::kVersion;
  auto server = HttpServer::Create(
      http, [&api](const api::Request& request) { return api.Handle(request); }, &logger);
  if (!server.ok()) return fail("listen_failed", server.status());

  logger.Info("listening", {{"address", config.listen_host}, {"port", (*server)->port()}});
  if (config.api_token.empty() && !config.ListensOnLoopbackOnly()) {
    logger.Warn("no_api_token",
                {{"detail",
                  "listening beyond loopback without an API token: anyone who can reach "
                  "this port can change cameras; set --api-token or CAMPOS_API_TOKEN"}});
  }
  (*server)->Run();
  server->reset();
  db->reset();  // closes the database: the last connection checkpoints the WAL into the file
  logger.Info("stopped");
  return 0;
}

}  // namespace campos::server

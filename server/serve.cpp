#include "server/serve.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cstdio>

#include <filesystem>
#include <optional>
#include <string_view>

#include <opencv2/core/utility.hpp>

#include "api/api.hpp"
#include "engine/thread_annotations.hpp"
#include "engine/version.hpp"
#include "server/cli/config.hpp"
#include "server/cli/demo.hpp"
#include "server/http/http_server.hpp"
#include "server/http/stream_hub.hpp"
#include "server/http/web_assets.hpp"
#include "server/live/ingest/ffmpeg_log.hpp"
#include "server/live/ingest/frame_source.hpp"
#include "server/live/ingest/source_check.hpp"
#include "server/live/live_service.hpp"
#include "server/live/model_file.hpp"
#include "server/live/notifying_repositories.hpp"
#include "server/live/sinks.hpp"
#include "server/log.hpp"
#include "server/store/audit_store.hpp"
#include "server/store/calibration_store.hpp"
#include "server/store/camera_store.hpp"
#include "server/store/migrations.hpp"
#include "server/store/site_store.hpp"
#include "server/store/sqlite.hpp"
#include "server/store/track_store.hpp"
#include "server/store/track_writer.hpp"

namespace campos::server {

// serve's configuration and demo live with the other commands, in server/cli.
using cli::ConfigInputs;
using cli::ProcessEnvironment;
using cli::ReadTextFile;
using cli::ResolveServeConfig;
using cli::ServeCommandLine;
using cli::ServeConfig;
using cli::ServeUsage;
using cli::SetUpDemo;

namespace {

// The demo's PETS video: the --demo-video path, or build/data/vtest.avi of the source tree this
// binary was built in (scripts/fetch-vtest puts it there), found from the binary's own path.
std::string DemoVideoPath(const ServeConfig& config) {
  if (!config.demo_video.empty()) return config.demo_video;
  std::error_code ec;
  std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  for (std::filesystem::path dir = self.parent_path(); !ec && !dir.empty();
       dir = dir.parent_path()) {
    std::filesystem::path candidate = dir / "data" / "vtest.avi";
    if (std::filesystem::exists(candidate, ec)) return candidate.string();
    if (dir == dir.root_path()) break;
  }
  return "build/data/vtest.avi";
}

// The live service's stream sink (server/live/sinks.hpp) in `campos serve`: the WebSocket hub.
// live/ does not know http/; this is where the two meet.
class HubStreamSink final : public StreamSink {
 public:
  explicit HubStreamSink(StreamHub* hub) : hub_(hub) {}
  void PublishPositions(const api::PositionsMessage& message) override {
    hub_->PublishPositions(message);
  }
  void PublishCamera(const api::CameraMessage& message) override { hub_->PublishCamera(message); }
  void PublishTrackEnd(const api::TrackEndMessage& message) override {
    hub_->PublishTrackEnd(message);
  }
  StreamSinkStats Stats() const override { return hub_->Stats(); }

 private:
  StreamHub* const hub_;
};

}  // namespace

// Each connection is a file descriptor; cameras, the database and its WAL need some more. Raises
// the soft limit toward the hard one when the connection limit needs it, and warns when even the
// hard limit is too low (connections beyond it would fail to be accepted, not get a 503).
void EnsureFileDescriptors(const ServeConfig& config, const Logger& logger) {
  constexpr rlim_t kSpare = 256;
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return;
  const rlim_t wanted = static_cast<rlim_t>(config.max_connections) + kSpare;
  if (limit.rlim_cur >= wanted) return;
  rlimit raised = limit;
  raised.rlim_cur = limit.rlim_max == RLIM_INFINITY ? wanted : std::min(wanted, limit.rlim_max);
  if (raised.rlim_cur > limit.rlim_cur && setrlimit(RLIMIT_NOFILE, &raised) == 0) {
    limit = raised;
  }
  if (limit.rlim_cur < wanted) {
    logger.Warn(
        "file_descriptor_limit",
        {{"limit", static_cast<long long>(limit.rlim_cur)},
         {"max_connections", config.max_connections},
         {"detail", "the open-file limit is below max-connections plus " + std::to_string(kSpare) +
                        ": raise it (ulimit -n) or lower --max-connections"}});
  }
}

// Ready: the database is open and migrated, and the last write of track points succeeded. A
// failing write (a full disk, a read-only file) makes it not ready, with the reason, while the
// live stream goes on and the points wait in the writer's queue for space to return.
namespace {

api::ReadinessCheck Readiness(store::Database* database, Mutex* db_mutex,
                              store::TrackWriter* track_writer) {
  return [database, db_mutex, track_writer]() -> engine::Status {
    {
      MutexLock lock(db_mutex);
      engine::Result<int> version = store::SchemaVersion(database);
      if (!version.ok()) return version.status();
      if (*version != store::BuiltinMigrations().back().version) {
        return engine::FailedPrecondition("database schema is at " + std::to_string(*version));
      }
    }
    store::TrackWriterStats w = track_writer->Stats();
    if (!w.last_error.empty()) {
      return engine::Unavailable("track points cannot be stored: " + w.last_error + " (" +
                                 std::to_string(w.queue_depth) +
                                 " points wait to be written; live positions still stream)");
    }
    return engine::Status::Ok();
  };
}

// Re-reads the token files (--api-token-file, --viewer-token-file) on SIGHUP: new requests see the
// new tokens at once; a WebSocket already open stays open. A file that cannot be read, or a pair
// that cannot serve, keeps the tokens in use and says why. Tokens given as flags or variables
// stay as they are.
void ReloadTokens(const ServeConfig& config, api::TokenStore* tokens, const Logger& logger) {
  if (config.api_token_file.empty() && config.viewer_token_file.empty()) return;
  engine::Result<api::Tokens> loaded = cli::LoadTokens(config, ReadTextFile);
  if (!loaded.ok()) {
    logger.Error("tokens_reload_failed",
                 {{"error", loaded.status().message()}, {"note", "the tokens in use are kept"}});
    return;
  }
  const bool viewer = !loaded->viewer_token.empty();
  tokens->Replace(std::move(loaded).value());
  logger.Info("tokens_reloaded", {{"viewer_token", viewer}});
}

HttpServerOptions HttpOptions(const ServeConfig& config, StreamHub* hub) {
  HttpServerOptions http;
  http.host = config.listen_host;
  http.port = config.listen_port;
  http.threads = config.threads;
  http.max_connections = config.max_connections;
  http.rate_limit.per_second = config.rate_limit;
  http.rate_limit.burst = config.rate_burst;
  http.server_header = std::string("campos/") + engine::kVersion;
  http.stream_hub = hub;
  http.max_mjpeg_clients = config.mjpeg_clients;
  http.mjpeg_bytes_per_second = config.mjpeg_rate;
  http.tls.cert_file = config.tls_cert;
  http.tls.key_file = config.tls_key;
  http.tls.plain_http =
      config.tls_redirect_plain_http ? PlainHttpPolicy::kRedirect : PlainHttpPolicy::kRefuse;
  http.cors_origins = config.cors_origins;
  return http;
}

void WarnIfOpenToAll(const ServeConfig& config, const api::Tokens& tokens, const Logger& logger) {
  if (!tokens.any() && !config.ListensOnLoopbackOnly()) {
    logger.Warn("no_api_token",
                {{"detail",
                  "listening beyond loopback without an API token: anyone who can reach "
                  "this port can read and change everything; set --api-token (and "
                  "--viewer-token for read-only clients)"}});
  }
  if (config.tls_cert.empty() && !config.ListensOnLoopbackOnly()) {
    logger.Warn("no_tls",
                {{"detail",
                  "listening beyond loopback without TLS: tokens, camera credentials and "
                  "positions cross the network readable by anyone on the path; set --tls-cert "
                  "and --tls-key (or serve behind a TLS proxy)"}});
  }
}

// The database, open and migrated; `event` names the step that failed.
engine::Result<std::unique_ptr<store::Database>> OpenStore(const ServeConfig& config,
                                                           const Logger& logger,
                                                           const char** event) {
  *event = "database_open_failed";
  engine::Result<std::unique_ptr<store::Database>> db = store::Database::Open(config.db_path);
  if (!db.ok()) return db.status();
  *event = "database_migration_failed";
  engine::Result<store::MigrationSummary> migrated =
      store::ApplyMigrations(db->get(), store::BuiltinMigrations());
  if (!migrated.ok()) return migrated.status();
  logger.Info("database_ready", {{"path", config.db_path},
                                 {"schema_from", migrated->from_version},
                                 {"schema_to", migrated->to_version},
                                 {"applied", migrated->applied}});
  return db;
}

// The demo site, when the database has no cameras yet (cli/demo.hpp).
engine::Status Demo(const ServeConfig& config, api::CameraRepository* cameras,
                    api::CalibrationRepository* calibrations, api::SiteRepository* site,
                    const Logger& logger) {
  auto demo = SetUpDemo(cameras, calibrations, site, DemoVideoPath(config));
  if (!demo.ok()) return demo.status();
  logger.Info(
      "demo",
      {{"cameras_added", demo->cameras}, {"pets_view001", demo->pets}, {"note", demo->pets_note}});
  return engine::Status::Ok();
}

}  // namespace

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
  // FFmpeg's own lines become JSON lines of this log (ingest/ffmpeg_log.hpp) from here on; its
  // stderr printing comes back once the logger goes.
  ingest::InstallFfmpegLog();
  ingest::SetFfmpegLogger(&logger);
  struct FfmpegLoggerReset {
    ~FfmpegLoggerReset() { ingest::SetFfmpegLogger(nullptr); }
  } ffmpeg_logger_reset;
  logger.Info("starting",
              {{"version", engine::kVersion},
               {"db", config.db_path},
               {"listen", config.listen_host + ":" + std::to_string(config.listen_port)},
               {"threads", config.threads}});

  EnsureFileDescriptors(config, logger);

  auto fail = [&logger](const std::string& event, const engine::Status& status) {
    logger.Error(event,
                 {{"error", status.message()}, {"code", engine::StatusCodeName(status.code())}});
    std::fprintf(stderr, "campos serve: %s\n", status.message().c_str());
    return 1;
  };

  engine::Result<api::Tokens> initial_tokens = cli::LoadTokens(config, ReadTextFile);
  if (!initial_tokens.ok()) return fail("config_invalid", initial_tokens.status());
  auto tokens = std::make_shared<api::TokenStore>(*initial_tokens);

  const char* db_event = "";
  engine::Result<std::unique_ptr<store::Database>> db = OpenStore(config, logger, &db_event);
  if (!db.ok()) return fail(db_event, db.status());

  Mutex db_mutex;  // the stores' shared connection: `database`
  store::SqliteCameraStore camera_store(db->get(), &db_mutex);
  store::SqliteCalibrationStore calibration_store(db->get(), &db_mutex);
  store::SqliteTrackStore track_store(db->get(), &db_mutex);
  store::SqliteSiteStore site_store(db->get(), &db_mutex);
  store::Database* database = db->get();

  if (config.demo) {
    if (engine::Status s = Demo(config, &camera_store, &calibration_store, &site_store, logger);
        !s.ok()) {
      return fail("demo_failed", s);
    }
  }

  std::int64_t max_track_id = 0;
  {
    MutexLock lock(&db_mutex);
    auto max_id = store::TrackWriter::MaxTrackId(database);
    if (!max_id.ok()) return fail("database_open_failed", max_id.status());
    max_track_id = *max_id;
  }
  store::TrackWriterOptions writer_options;
  writer_options.retention_days = config.retention_days;
  auto writer = store::TrackWriter::Open(config.db_path, writer_options, &logger);
  if (!writer.ok()) return fail("database_open_failed", writer.status());

  StreamHub hub;
  LiveServiceOptions live_options;
  live_options.workers = config.workers;
  live_options.positions_rate_hz = config.stream_rate_hz;
  live_options.first_track_id = max_track_id + 1;
  // The CNN detector's model, shared by the cameras whose detector is cnn or hybrid. Without it
  // they run the motion model, and their status says why (live/camera_stage.hpp). Each worker
  // runs its own copy of the net; the workers are the parallelism, so OpenCV's own threads are
  // one (cv::setNumThreads is process-wide).
  cv::setNumThreads(1);
  const std::string model_path = config.model_path.empty() ? DefaultModelPath() : config.model_path;
  if (auto model = LoadModelFile(model_path); model.ok()) {
    live_options.pipeline.cnn_model = std::move(*model);
    logger.Info("model_loaded",
                {{"path", model_path}, {"sha256", live_options.pipeline.cnn_model->sha256()}});
  } else {
    live_options.model_error =
        "the model " + model_path + " is not usable (" + model.status().message() + ")";
    logger.Warn("model_unavailable", {{"path", model_path}, {"reason", model.status().message()}});
  }
  if (std::string why; !live_options.IsValid(&why)) {
    return fail("config_invalid", engine::InvalidArgument(why));
  }
  HubStreamSink stream(&hub);
  LiveService live(live_options, &camera_store, &calibration_store,
                   LiveSinks{.stream = &stream, .tracks = writer->get()}, &logger);
  hub.SetWelcome([&live] { return live.CameraStateMessages(); });
  auto changed = [&live](std::int64_t id) { live.CameraChanged(id); };
  NotifyingCameraRepository cameras(&camera_store, changed);
  NotifyingCalibrationRepository calibrations(&calibration_store, changed);
  api::ReadinessCheck readiness = Readiness(database, &db_mutex, writer->get());
  api::ApiServices services;
  services.cameras = &cameras;
  services.calibrations = &calibrations;
  services.tracks = &track_store;
  services.live = &live;
  services.site = &site_store;
  services.site_coverage = {live_options.coverage.person_height_m,
                            live_options.coverage.min_person_px};
  services.readiness = readiness;
  ingest::LocalSourceChecker source_checker;  // the door: files and sim scenes must be there
  services.sources = &source_checker;
  store::SqliteAuditLog audit(db->get(), &db_mutex);
  api::ApiOptions api_options;
  api_options.tokens = tokens;
  api_options.map_tiles = config.map_tiles;  // GET /api/v1/session; the pages' policy allows it
  api_options.audit = &audit;
  api_options.on_audit_failure = [&logger](const engine::Status& s) {
    logger.Error("audit_append_failed", {{"error", s.message()}});
  };
  api::Api api(services, std::move(api_options));

  HttpServerOptions http = HttpOptions(config, &hub);
  http.tokens = tokens;
  http.on_reload = [&config, tokens, &logger] { ReloadTokens(config, tokens.get(), logger); };
  const WebAssets web(WebAssetOptions{config.map_tiles});
  auto server = HttpServer::Create(
      http,
      [&api, &web](const api::Request& request) {
        if (std::optional<api::Response> page = web.Serve(request)) return std::move(*page);
        return api.Handle(request);
      },
      &logger);
  if (!server.ok()) return fail("listen_failed", server.status());

  logger.Info("listening", {{"address", config.listen_host}, {"port", (*server)->port()}});
  WarnIfOpenToAll(config, *initial_tokens, logger);
  ingest::PrepareFfmpegEnvironment();  // process-wide FFmpeg options, before any capture thread
  live.Start();
  (*server)->Run();
  // Stopping: the cameras first, then fusion hands its last points to the writer, which commits
  // everything before the database closes (the SIGTERM path).
  hub.CloseAll();
  server->reset();
  live.Stop();
  (*writer)->Stop();
  store::TrackWriterStats written = (*writer)->Stats();
  logger.Info("tracks_flushed", {{"points_written", written.points_written},
                                 {"points_dropped", written.points_dropped},
                                 {"write_errors", written.write_errors}});
  writer->reset();
  db->reset();  // closes the database: the last connection checkpoints the WAL into the file
  logger.Info("stopped");
  return 0;
}

}  // namespace campos::server

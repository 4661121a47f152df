// service_bench's fan-out measurement (section 4 of bench/service_bench.cpp).
#include "bench/service_bench.hpp"

namespace campos::bench {
namespace {

// ---------------------------------------------------------------------------------------------
// 4. Fan-out: many reading clients on one io_context, on one thread.

// What the reading clients saw. Touched only on the io thread while it runs; read after it ends.
struct FanOutTally {
  int connected = 0;
  int failed = 0;
  int closed_by_server = 0;  // reading clients the server closed or reset while measuring
  std::string first_error;
  bool recording = false;
  long messages = 0;               // positions messages while recording
  long others = 0;                 // other messages (track_end, camera) while recording
  std::vector<double> latency_ms;  // receive time - message time
};

// One reading WebSocket client. Owned by the pool's vector; lives on the io thread.
class ReadingClient : public std::enable_shared_from_this<ReadingClient> {
 public:
  ReadingClient(net::io_context* ioc, FanOutTally* tally, std::function<void()> settled)
      : ws_(*ioc), tally_(tally), settled_(std::move(settled)) {}

  void Start(const tcp::endpoint& endpoint) {
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(30));
    beast::get_lowest_layer(ws_).async_connect(endpoint, [self = shared_from_this(),
                                                          endpoint](beast::error_code ec) {
      if (ec) return self->Fail(ec, "connect");
      beast::get_lowest_layer(self->ws_).expires_never();
      self->ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::client));
      self->ws_.async_handshake("127.0.0.1:" + std::to_string(endpoint.port()), "/api/v1/stream",
                                [self](beast::error_code hec) {
                                  if (hec) return self->Fail(hec, "handshake");
                                  ++self->tally_->connected;
                                  self->settled_();
                                  self->Read();
                                });
    });
  }

  void Close() {
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

 private:
  void Fail(beast::error_code ec, const char* what) {
    ++tally_->failed;
    if (tally_->first_error.empty()) tally_->first_error = std::string(what) + ": " + ec.message();
    settled_();
  }

  void Read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->OnRead(ec);
    });
  }

  void OnRead(beast::error_code ec) {
    if (ec) {
      if (tally_->recording) ++tally_->closed_by_server;
      return;
    }
    const std::int64_t received = UnixNowMs();
    if (tally_->recording) {
      // The messages start {"type":"positions","time":N,...}: a scan, not a parse, keeps this
      // client's own cost out of the latency.
      const auto data = buffer_.cdata();
      const std::string_view text(static_cast<const char*>(data.data()), data.size());
      if (text.substr(0, 40).find("\"positions\"") != std::string_view::npos) {
        const std::size_t at = text.find("\"time\":");
        std::int64_t time_ms = 0;
        if (at != std::string_view::npos) {
          const char* begin = text.data() + at + 7;
          std::from_chars(begin, text.data() + text.size(), time_ms);
        }
        ++tally_->messages;
        if (time_ms > 0) tally_->latency_ms.push_back(static_cast<double>(received - time_ms));
      } else {
        ++tally_->others;
      }
    }
    buffer_.consume(buffer_.size());
    Read();
  }

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  FanOutTally* tally_;
  std::function<void()> settled_;
};

}  // namespace

std::optional<FanOutFigures> FanOut(const campos::testing::TempDir& dir, const Stream& stream,
                                    const BenchOptions& o, std::string* error) {
  auto service = Service::Start(dir, "fanout", error);
  if (service == nullptr) return std::nullopt;
  if (!service->AddCameras(o.fanout_cameras, "file://" + stream.video + "?loop=1",
                           stream.calibration, o.CameraOptions(), error) ||
      !service->WaitStreaming(std::chrono::seconds(120), error)) {
    return std::nullopt;
  }
  FanOutFigures f;
  f.cameras = o.fanout_cameras;
  f.clients = o.fanout_clients;
  f.slow = o.slow_clients;

  // The slow ones first, so that they are behind by the time the measurement starts.
  campos::testing::WsClientOptions slow_options;
  slow_options.receive_buffer_bytes = 4096;
  std::vector<std::unique_ptr<campos::testing::WsClient>> slow;
  for (int i = 0; i < o.slow_clients; ++i) {
    slow.push_back(std::make_unique<campos::testing::WsClient>(service->port(), "/api/v1/stream",
                                                               slow_options));
    if (slow.back()->connected()) ++f.slow_connected;
  }

  net::io_context ioc;
  FanOutTally tally;
  std::vector<std::shared_ptr<ReadingClient>> clients;
  const tcp::endpoint endpoint(net::ip::address_v4::loopback(),
                               static_cast<unsigned short>(service->port()));
  // At most kInFlight handshakes at once, so that the listen backlog never overflows.
  constexpr int kInFlight = 32;
  int started = 0;
  std::function<void()> start_next = [&] {
    if (started >= o.fanout_clients) return;
    ++started;
    auto c = std::make_shared<ReadingClient>(&ioc, &tally, [&] { start_next(); });
    clients.push_back(c);
    c->Start(endpoint);
  };
  net::post(ioc, [&] {
    for (int i = 0; i < kInFlight; ++i) start_next();
  });
  auto guard = net::make_work_guard(ioc);
  std::thread io([&] { ioc.run(); });

  auto on_io = [&](auto fn) {  // runs fn on the io thread and waits for it
    std::promise<void> done;
    net::post(ioc, [&] {
      fn();
      done.set_value();
    });
    done.get_future().wait();
  };
  const auto connect_deadline = SteadyClock::now() + std::chrono::seconds(120);
  bool settled = false;
  while (!settled && SteadyClock::now() < connect_deadline) {
    on_io([&] { settled = tally.connected + tally.failed >= o.fanout_clients; });
    if (!settled) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  Sleep(std::min(o.warmup_s, 2.0));
  const auto m0 = service->Metrics();
  const double cpu0 = ProcessCpuSeconds(service->pid());
  const auto t0 = SteadyClock::now();
  on_io([&] { tally.recording = true; });
  Sleep(o.fanout_s);
  on_io([&] { tally.recording = false; });
  const double dt = Seconds(SteadyClock::now() - t0);
  const double cpu1 = ProcessCpuSeconds(service->pid());
  const auto m1 = service->Metrics();
  const double stalled_bytes = ServerSendQueueBytes(service->port());
  on_io([&] {
    for (auto& c : clients) c->Close();
  });
  guard.reset();
  ioc.stop();
  io.join();
  clients.clear();
  slow.clear();

  auto metric = [](const std::map<std::string, double>& m, const std::string& key) {
    auto it = m.find(key);
    return it == m.end() ? NAN : it->second;
  };
  f.connected = tally.connected;
  f.closed_fast = tally.closed_by_server;
  f.first_error = tally.first_error;
  f.p50_ms = Quantile(tally.latency_ms, 0.5);
  f.p99_ms = Quantile(tally.latency_ms, 0.99);
  f.max_ms = Quantile(tally.latency_ms, 1.0);
  f.messages_per_s = static_cast<double>(tally.messages) / dt;
  f.others_per_s = static_cast<double>(tally.others) / dt;
  if (f.slow_connected > 0) f.stalled_kib = stalled_bytes / 1024 / f.slow_connected;
  f.server_sent_per_s =
      (metric(m1, "campos_ws_messages_sent_total") - metric(m0, "campos_ws_messages_sent_total")) /
      dt;
  f.coalesced = metric(m1, "campos_ws_positions_coalesced_total");
  f.slow_disconnected = metric(m1, "campos_ws_slow_clients_disconnected_total");
  f.cores_used = (cpu1 - cpu0) / dt;
  if (tally.connected == 0) {
    *error = "no reading client connected: " + tally.first_error;
    return std::nullopt;
  }
  return f;
}

}  // namespace campos::bench

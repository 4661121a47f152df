#include "server/http/stream_hub.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <utility>

namespace campos::server {
namespace {

using Clock = std::chrono::steady_clock;

std::int64_t UnixNowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

struct StreamHub::Counters {
  std::atomic<std::int64_t> sent{0};
  std::atomic<std::int64_t> coalesced{0};
  std::atomic<std::int64_t> dropped{0};
  std::atomic<std::int64_t> slow{0};
};

bool StreamHubOptions::IsValid(std::string* error) const {
  if (max_queue_messages < 2) {
    *error = "max_queue_messages must be at least 2";
    return false;
  }
  if (max_queue_bytes < 1024) {
    *error = "max_queue_bytes must be at least 1024";
    return false;
  }
  for (auto [name, value] : {std::pair{"slow_client_timeout_s", slow_client_timeout_s},
                             std::pair{"ping_interval_s", ping_interval_s},
                             std::pair{"close_timeout_s", close_timeout_s}}) {
    if (!std::isfinite(value) || value <= 0 || value > 86400) {
      *error = std::string(name) + " must be a number of seconds above 0 and at most 86400";
      return false;
    }
  }
  return true;
}

// ---- StreamClient ----

StreamClient::StreamClient(StreamHub* hub, api::StreamFilter filter, Wake wake)
    : hub_(hub), filter_(std::move(filter)), wake_(std::move(wake)), progress_(Clock::now()) {}

void StreamClient::EnqueueLocked(std::shared_ptr<const std::string> text, bool positions,
                                 Clock::time_point now) {
  if (closing_ || detached_) return;
  const StreamHubOptions& options = hub_->options_;
  if (queue_.empty() && !in_flight_) progress_ = now;  // it was keeping up until now
  if (now - progress_ > Seconds(options.slow_client_timeout_s)) {
    ++hub_->counters_->slow;
    RequestCloseLocked({1008, "too slow"});
    return;
  }
  if (positions) {
    auto old =
        std::find_if(queue_.begin(), queue_.end(), [](const Entry& e) { return e.positions; });
    if (old != queue_.end()) {
      queue_bytes_ -= old->text->size();
      queue_.erase(old);
      ++hub_->counters_->coalesced;
    }
  }
  // Make room: drop the oldest (a waiting positions frame counts as coalesced, it is replaced by
  // newer state; anything else is a dropped message).
  while (!queue_.empty() && (queue_.size() + 1 > options.max_queue_messages ||
                             queue_bytes_ + text->size() > options.max_queue_bytes)) {
    if (queue_.front().positions) {
      ++hub_->counters_->coalesced;
    } else {
      ++hub_->counters_->dropped;
    }
    queue_bytes_ -= queue_.front().text->size();
    queue_.pop_front();
  }
  queue_bytes_ += text->size();
  queue_.push_back({std::move(text), positions});
  WakeLocked();
}

void StreamClient::RequestCloseLocked(StreamClose close) {
  if (closing_) return;
  closing_ = true;
  close_ = std::move(close);
  queue_.clear();
  queue_bytes_ = 0;
  // Wake even while a write is in flight: the transport can start the close alongside it.
  idle_ = false;
  if (wake_) wake_();
}

void StreamClient::WakeLocked() {
  if (!idle_ || !wake_) return;
  idle_ = false;
  wake_();
}

std::optional<StreamClient::Item> StreamClient::Next() {
  MutexLock lock(&mutex_);
  if (close_) {
    Item item;
    item.close = std::exchange(close_, std::nullopt);
    return item;
  }
  if (queue_.empty() || in_flight_) {
    idle_ = !in_flight_;
    return std::nullopt;
  }
  Item item;
  item.text = std::move(queue_.front().text);
  queue_bytes_ -= item.text->size();
  queue_.pop_front();
  in_flight_ = true;
  return item;
}

std::optional<StreamClose> StreamClient::TakeClose() {
  MutexLock lock(&mutex_);
  return std::exchange(close_, std::nullopt);
}

void StreamClient::Sent() {
  MutexLock lock(&mutex_);
  in_flight_ = false;
  progress_ = Clock::now();
  ++hub_->counters_->sent;
}

void StreamClient::Receive(std::string_view text) {
  engine::Result<api::StreamFilter> parsed = api::ParseSubscribe(text);
  std::int64_t now_ms = UnixNowMs();
  MutexLock lock(&mutex_);
  std::string answer;
  if (parsed.ok()) {
    filter_ = *parsed;
    answer = api::SubscribedJson(now_ms, filter_);
  } else {
    answer = api::ErrorMessageJson(now_ms, parsed.status().message());
  }
  EnqueueLocked(std::make_shared<const std::string>(std::move(answer)), false, Clock::now());
}

void StreamClient::Detach() {
  {
    MutexLock lock(&mutex_);
    if (detached_) return;
    detached_ = true;
    wake_ = nullptr;
    queue_.clear();
    queue_bytes_ = 0;
  }
  hub_->Forget(this);
}

api::StreamFilter StreamClient::filter() const {
  MutexLock lock(&mutex_);
  return filter_;
}

// ---- StreamHub ----

StreamHub::StreamHub(StreamHubOptions options)
    : options_(std::move(options)), counters_(std::make_unique<Counters>()) {}

StreamHub::~StreamHub() = default;

std::shared_ptr<StreamClient> StreamHub::Connect(api::StreamFilter filter,
                                                 StreamClient::Wake wake) {
  std::function<std::vector<std::string>()> welcome;
  {
    MutexLock lock(&mutex_);
    welcome = welcome_;
  }
  std::vector<std::string> first;
  if (welcome) first = welcome();
  std::shared_ptr<StreamClient> client(new StreamClient(this, std::move(filter), std::move(wake)));
  {
    MutexLock client_lock(&client->mutex_);
    auto now = Clock::now();
    for (std::string& text : first) {
      client->EnqueueLocked(std::make_shared<const std::string>(std::move(text)), false, now);
    }
  }
  MutexLock lock(&mutex_);
  clients_.push_back(client);
  ++clients_total_;
  return client;
}

void StreamHub::Forget(StreamClient* client) {
  MutexLock lock(&mutex_);
  std::erase_if(clients_, [client](const auto& c) { return c.get() == client; });
}

void StreamHub::SetWelcome(std::function<std::vector<std::string>()> welcome) {
  MutexLock lock(&mutex_);
  welcome_ = std::move(welcome);
}

void StreamHub::Publish(bool positions, const TextFor& text_for) {
  // Serialised once per distinct filter seen in this round; most clients share a few filters.
  std::vector<std::pair<api::StreamFilter, std::shared_ptr<const std::string>>> texts;
  auto now = Clock::now();
  MutexLock lock(&mutex_);
  bool any_closed = false;
  for (const std::shared_ptr<StreamClient>& client : clients_) {
    MutexLock client_lock(&client->mutex_);
    if (client->closing_) continue;
    // A loop, not find_if: the analysis would see a lambda's read of filter_ without this lock.
    auto it = texts.begin();
    while (it != texts.end() && !(it->first == client->filter_)) ++it;
    if (it == texts.end()) {
      texts.emplace_back(client->filter_, text_for(client->filter_));
      it = std::prev(texts.end());
    }
    if (it->second) client->EnqueueLocked(it->second, positions, now);
    any_closed = any_closed || client->closing_;
  }
  // A closing client costs the publisher nothing more; the transport still ends its connection.
  if (any_closed) {
    std::erase_if(clients_, [](const std::shared_ptr<StreamClient>& c) {
      MutexLock client_lock(&c->mutex_);
      return c->closing_;
    });
  }
}

void StreamHub::PublishPositions(const api::PositionsMessage& message) {
  Publish(true, [&message](const api::StreamFilter& filter) {
    return std::make_shared<const std::string>(api::ToJson(message, filter));
  });
}

void StreamHub::PublishCamera(const api::CameraMessage& message) {
  auto text = std::make_shared<const std::string>(api::ToJson(message));
  Publish(false, [&](const api::StreamFilter& filter) {
    return filter.PassesCamera(message.camera_id) ? text : nullptr;
  });
}

void StreamHub::PublishTrackEnd(const api::TrackEndMessage& message) {
  auto text = std::make_shared<const std::string>(api::ToJson(message));
  Publish(false, [&](const api::StreamFilter& filter) {
    return filter.PassesTrackEnd(message.cameras) ? text : nullptr;
  });
}

StreamHubStats StreamHub::Stats() const {
  StreamHubStats stats;
  {
    MutexLock lock(&mutex_);
    stats.clients = clients_.size();
    stats.clients_total = clients_total_;
    for (const auto& client : clients_) {
      MutexLock client_lock(&client->mutex_);
      stats.messages_queued += client->queue_.size();
    }
  }
  stats.messages_sent = counters_->sent.load();
  stats.positions_coalesced = counters_->coalesced.load();
  stats.messages_dropped = counters_->dropped.load();
  stats.slow_clients_disconnected = counters_->slow.load();
  return stats;
}

void StreamHub::CloseAll() {
  MutexLock lock(&mutex_);
  for (const auto& client : clients_) {
    MutexLock client_lock(&client->mutex_);
    client->RequestCloseLocked({1001, "server shutting down"});
  }
  clients_.clear();
}

}  // namespace campos::server

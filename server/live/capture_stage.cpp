#include "server/live/capture_stage.hpp"

#include <utility>

#include "api/source_url.hpp"

namespace campos::server {
namespace {

// A file read as fast as possible (pace=fast) waits for room in its slot instead of dropping:
// its frames are all wanted. Live sources drop the oldest.
bool WantsBackpressure(const std::string& url) {
  auto spec = ingest::ParseSourceUrl(url);
  return spec.ok() && spec->kind == ingest::SourceKind::kFile && !spec->realtime;
}

}  // namespace

CaptureStage::CaptureStage(const api::Camera& record, const ingest::CaptureOptions& options,
                           std::shared_ptr<CameraStage> stage, CameraScheduler* scheduler,
                           StateChanged on_state, const Logger* logger)
    : stage_(std::move(stage)),
      scheduler_(scheduler),
      slot_(std::make_shared<CameraSlot>(stage_, WantsBackpressure(record.url))) {
  // The capture's threads end in Stop, before the slot and the stage can go.
  CameraScheduler* const s = scheduler_;
  CameraStage* const st = stage_.get();
  std::shared_ptr<CameraSlot> slot = slot_;
  capture_ = std::make_unique<ingest::CameraCapture>(
      record.url, options, [s, slot](ingest::Frame&& frame) { s->Offer(slot, std::move(frame)); },
      [st, on_state = std::move(on_state)](api::CameraState state, const std::string& error) {
        if (st->SetState(state, error) && on_state) on_state(*st);
      },
      logger, ingest::SourceFactory{}, LogCamera{record.id, record.name});
}

CaptureStage::~CaptureStage() { Stop(); }

void CaptureStage::Start() { capture_->Start(); }

void CaptureStage::Stop() {
  stage_->MarkStopped();
  scheduler_->Close(*slot_);
  capture_->Stop();
}

}  // namespace campos::server

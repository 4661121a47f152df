// The sample-based random background model (the ViBe family: Barnich and Van Droogenbroeck,
// IEEE TIP 2011), the paper's choice of background model, written for speed.
//
// Every pixel keeps N past values (samples). A new value v is background when at least
// `min_matches` samples s satisfy |v - s| < R (grey) or |dB| + |dG| + |dR| < R_colour (colour,
// L1). A background pixel replaces one of its own samples, chosen at random, with probability
// 1/phi (conservative update: foreground never enters the model), and, with probability 1/phi,
// one random sample of a random 8-neighbour (spatial propagation: ghosts and stopped objects are
// eaten from their borders). A rare update of foreground pixels (absorb_subsampling) lets a target
// that stops for long join the background.
//
// Memory layout: sample k of channel c is the plane k*C + c, W*H bytes, row-major. Segmentation
// walks a row of the frame against one plane at a time, so the inner loop is a byte-wise abs-diff
// and compare over contiguous memory that the compiler vectorises; a row stops reading planes
// once every pixel in it has `min_matches` matches (most rows of a background image need two).
// Randomness comes from tables filled once from the seed (update gaps with mean phi, sample
// indices, neighbour offsets), read from a per-frame random start: no random-number call per pixel.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "engine/detect/background_model.hpp"

namespace campos::engine::detect {

struct VibeOptions {
  int samples = 20;  // N, samples per pixel, 2..64
  // R, grey levels, 1..255, for the grey model. ViBe's published default is 20. On PETS S2L1
  // (MPEG-4, 768x576) a larger R scores better in grey on the annotated frames 1-450 and worse on
  // the held-out frames 451-795 (F1 at IoU 0.5, band test, warm-up: R 20: 0.648 / 0.812, 28:
  // 0.699 / 0.796, 35: 0.710 / 0.766, before the slimness rule for merges); 28 has the best mean.
  int radius = 28;
  int min_matches = 2;   // #min, 1..samples
  int subsampling = 16;  // phi: a background pixel updates with probability 1/phi, 1..256
  // true: BGR frames are modelled in colour (grey frames still get the grey model); false: the
  // grey model for every frame (BGR frames are converted), about half the cost.
  bool colour = true;
  // The colour model's radius: L1 distance over B, G, R, 3..255. 60 is ViBe's published 20 per
  // channel, three times. Of 48-84 it scored best on PETS 1-450 (tied with 72), within 0.003 of
  // the best (48) on the held-out frames, and best of 60-84 on the simulator (docs/benchmarks.md).
  int colour_radius = 60;
  bool propagate = true;  // spatial propagation into a random neighbour
  // Frames after the initialisation over which the update probability rises from 1 to 1/phi
  // (0: 1/phi from the start, as published). See Gap() in vibe.cpp. PETS S2L1 starts with eight
  // people in view; without the warm-up their ghosts stay for hundreds of frames.
  int warmup_frames = 150;
  // A foreground pixel also updates its own model, with probability 1/absorb_subsampling (0:
  // never, ViBe's strict conservative update). Without it a uniform target that stops is never
  // absorbed (propagation only eats ghosts, whose pixels already look like the background); with
  // the default, the first pixels of a target that stands still join the background after about
  // 2 x 512 frames (40 s at 25 fps) and propagation finishes the rest.
  int absorb_subsampling = 512;
  std::uint32_t seed = 1;
  int threads = 1;  // rows of the segmentation in parallel (cv::parallel_for_); 1: this thread

  bool IsValid(std::string* error) const;
};

// kInvalidArgument with the reason when the options are not valid.
Result<std::unique_ptr<BackgroundModel>> CreateVibe(const VibeOptions& options);

}  // namespace campos::engine::detect

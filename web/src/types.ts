// The shapes of campos's public API (GET /api/v1/openapi.json is the reference). Metres, world
// frame with Z up; times are Unix ms in stream messages and RFC 3339 strings in REST answers.

export type CameraState =
  | "connecting" | "streaming" | "stalled" | "reconnecting" | "failed" | "disabled" | "deleted";

export type DetectorKind = "motion" | "cnn" | "hybrid";

export interface CameraOptions { detector?: DetectorKind; model?: "ours" | "mog2"; shadow?: string; grey?: boolean; max_range_m?: number; detect_fps?: number; analysis_long_side?: number }

export interface Camera {
  id: number;
  name: string;
  url: string;
  enabled: boolean;
  description: string;
  options: CameraOptions;
  created_at: string;
  updated_at: string;
  calibration_version: number | null;  // the active calibration's version; null: uncalibrated
}

export interface CameraCreate {
  name: string;
  url: string;
  enabled?: boolean;
  description?: string;
  options?: CameraOptions;
}

export interface CameraStatus {
  id: number;
  state: CameraState;
  since: string | null;
  last_error: string;
  positioning: boolean;
  positioning_error: string;
  frame_size: { width: number; height: number } | null;
  fps_in: number;
  fps_out: number;
  frames_in: number;
  frames_processed: number;
  frames_analysed?: number;
  frames_dropped: number;
  reconnects: number;
  processing_ms: number;
  latency_ms: number;
  last_frame: string | null;
  tracks: number;
  detector?: DetectorKind | "";  // the kind running (an older server sends none)
  detector_note?: string;        // why it is not the one options.detector asks for; "" when it is
}

export interface ImageSize { width: number; height: number }

// X_c = R X_w + t; pixels with (0, 0) the centre of the top-left pixel.
export interface Calibration {
  version: 1;
  source?: string;
  image_size: ImageSize;
  intrinsics: { fx: number; fy: number; cx: number; cy: number; skew?: number };
  distortion: { model: "none" | "opencv" | "tsai"; k1?: number; k2?: number; p1?: number; p2?: number; k3?: number };
  camera_from_world: { rotation: number[][]; translation_m: number[] };
  ground_z_m?: number;
  camera_centre_m?: number[];
}

export interface QualityPoint {
  name: string;
  pixel: number[];
  world_m: number[];
  projected_px: number[];
  reprojection_px: number | null;
  ground_error_m: number | null;
  inlier: boolean;
}

export interface QualityReport {
  rms_px: number | null;
  max_px: number | null;
  rms_ground_m: number | null;
  points: QualityPoint[];
  segments: { name: string; length_m: number; measured_m: number | null; error_m: number | null }[];
  // Metres of ground per pixel of image error, per cell of cell_px pixels, row-major; null where
  // the cell does not see the ground.
  error_grid: { columns: number; rows: number; cell_px: number; metres_per_px: (number | null)[] };
}

export interface SolverSummary {
  termination: string;
  message: string;
  iterations: number;
  initial_rms_px: number | null;
  final_rms_px: number | null;
  rejected: number[];  // the indices of the correspondences left out
  warnings: string[];
}

export interface Correspondence { u: number; v: number; x: number; y: number; z: number; name?: string }

// The vanishing-line input of POST .../calibration/solve (method "vanishing").
export interface VanishingLines {
  x: number[][];  // [[u1, v1, u2, v2], ...]
  y: number[][];
  z?: number[][];
  origin_px: number[];
  reference: { axis: "x" | "y" | "z"; segment_px: number[]; length_m: number } | { camera_height_m: number };
}

export interface SolveRequest {
  method: "points" | "vanishing";
  image_size: ImageSize;
  correspondences?: Correspondence[];
  lines?: VanishingLines;
  ransac?: boolean;
  threshold_px?: number;
  ground_z_m?: number;
  apply?: boolean;
}

export interface SolveResult {
  calibration: Calibration;
  summary: SolverSummary;
  quality: QualityReport;
  vanishing?: unknown;
  applied: boolean;
  version?: number;
}

export interface StoredCalibration {
  camera_id: number;
  version: number;
  active: boolean;
  method: string;
  created_at: string;
  calibration: Calibration;
  summary?: SolverSummary;
  quality?: QualityReport;
  vanishing?: unknown;
  inputs?: SolveRequest;  // what the solve was given, when it was solved
}

export interface StreamTarget {
  id: number;
  x: number;
  y: number;
  vx: number;
  vy: number;
  cov: [number, number, number];  // xx, xy, yy in m^2
  height: number | null;
  cameras: number[];
  class?: string;  // classes.ts's ObjectClass; read it with classOf (an older server sends none)
}

export type StreamMessage =
  | { type: "positions"; time: number; latest_capture: number; targets: StreamTarget[] }
  | { type: "camera"; time: number; camera: number; name: string; state: CameraState; error: string }
  | { type: "track_end"; time: number; id: number; start: number }
  | { type: "subscribed"; time: number; [key: string]: unknown }
  | { type: "error"; time: number; detail?: string; [key: string]: unknown };

export interface TrackSummary {
  id: number;
  start: string;
  end: string | null;
  last: string;
  cameras: number[];
  point_count: number;
  bbox: [number, number, number, number];
  class?: string;  // classes.ts's ObjectClass; read it with classOf
}

export interface TrackPoint {
  t: string;
  x: number;
  y: number;
  cov: [number, number, number];
  height: number | null;
  cameras: number[];
}

export interface TrackList { tracks: TrackSummary[]; next_cursor?: string | null }
export interface TrackDetail extends TrackSummary { points: TrackPoint[]; truncated: boolean }

// RFC 9457 problem details, as every error answer carries.
export interface Problem {
  type?: string;
  title?: string;
  status?: number;
  detail?: string;
  errors?: { field?: string; pointer?: string; detail: string }[];
}

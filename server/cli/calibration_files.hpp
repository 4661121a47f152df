// The files the calibration commands read and write: CSV control points and known segments, a
// homography, our calibration JSON (read), and a whole-or-nothing write.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "engine/calib/calibration.hpp"
#include "engine/calib/points_solver.hpp"
#include "engine/status.hpp"

namespace campos::server::cli {

// A finite number, the whole text; else kInvalidArgument "WHAT needs a number, not 'TEXT'".
engine::Result<double> ParseNumber(const std::string& text, const std::string& what);
// "WIDTHxHEIGHT", 1 to 100000 a side; else kInvalidArgument naming `what`.
engine::Result<cv::Size> ParseSize(const std::string& text, const std::string& what);

// Writes the whole text or nothing: a temporary file beside the target, then a rename.
engine::Status WriteFileAtomically(const std::string& path, const std::string& text);
// Our calibration JSON (api/calibration_json.hpp); the message names the fields at fault.
engine::Result<engine::calib::Calibration> ReadCalibration(const std::string& path);
// Rows "u,v,x,y,z[,name]" (pixels, metres).
engine::Result<std::vector<engine::calib::Correspondence>> ReadCorrespondences(
    const std::string& path);
// Rows "u1,v1,u2,v2,length_m[,ground|vertical[,name]]": known lengths for the quality report
// (both ends on the ground, or a vertical one from its foot (u1, v1) up to (u2, v2)).
engine::Result<std::vector<engine::calib::KnownSegment>> ReadSegments(const std::string& path);
// A 3x3 image-to-ground homography: 9 numbers, row by row (',', ';', '[', ']' as spaces, '#'
// comments).
engine::Result<Eigen::Matrix3d> ReadHomography(const std::string& path);

}  // namespace campos::server::cli

#pragma once
// Basic numeric types (and two helpers) shared by every module.
#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <cstdint>

namespace jampack {
using Vec3 = Eigen::Vector3d;   // a 3-vector (position, velocity, force, ...)
using Mat3 = Eigen::Matrix3d;   // a 3x3 matrix (box, stress, strain)
using Index = std::int64_t;     // particle / contact indices in files and APIs

// True when every component of v is finite.
inline bool AllFinite(const Vec3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

// Wall-clock timing of the summaries' *_seconds fields.
using Clock = std::chrono::steady_clock;
// Wall seconds since t0.
inline double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
}  // namespace jampack

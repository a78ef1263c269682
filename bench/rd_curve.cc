#include "bench/rd_curve.h"

#include <algorithm>
#include <cmath>

namespace mocast::bench {

std::vector<RdPoint> MonotoneRdCurve(std::span<const RdPoint> points) {
  std::vector<RdPoint> sorted;
  for (const RdPoint& p : points) {
    if (std::isfinite(p.bps) && p.bps > 0 && !std::isnan(p.vpsnr_db)) {
      sorted.push_back(p);
    }
  }
  // By VPSNR descending (ties: lower rate first); then a point stays only
  // when its rate is below that of every point with at least its VPSNR.
  std::sort(sorted.begin(), sorted.end(),
            [](const RdPoint& a, const RdPoint& b) {
              return a.vpsnr_db != b.vpsnr_db ? a.vpsnr_db > b.vpsnr_db
                                              : a.bps < b.bps;
            });
  std::vector<RdPoint> curve;
  for (const RdPoint& p : sorted) {
    if (curve.empty() || p.bps < curve.back().bps) curve.push_back(p);
  }
  std::reverse(curve.begin(), curve.end());
  return curve;
}

std::optional<double> RateForVpsnr(std::span<const RdPoint> points,
                                   double target_db) {
  if (!std::isfinite(target_db)) return std::nullopt;
  const std::vector<RdPoint> curve = MonotoneRdCurve(points);
  for (size_t i = 0; i < curve.size(); ++i) {
    if (curve[i].vpsnr_db < target_db) continue;
    if (curve[i].vpsnr_db == target_db) return curve[i].bps;
    if (i == 0) return std::nullopt;  // every point is above the target
    const RdPoint& lo = curve[i - 1];
    const RdPoint& hi = curve[i];
    if (std::isinf(hi.vpsnr_db)) return hi.bps;
    const double t = (target_db - lo.vpsnr_db) / (hi.vpsnr_db - lo.vpsnr_db);
    return std::exp(std::log(lo.bps) +
                    t * (std::log(hi.bps) - std::log(lo.bps)));
  }
  return std::nullopt;
}

absl::StatusOr<std::vector<SweepPoint>> SweepToBracket(
    std::span<const double> grid, int start, double low_db, double high_db,
    const std::function<absl::StatusOr<RdPoint>(double)>& evaluate) {
  std::vector<SweepPoint> up, down;
  const int n = static_cast<int>(grid.size());
  if (n == 0) return up;
  start = std::clamp(start, 0, n - 1);
  for (int i = start; i < n; ++i) {
    absl::StatusOr<RdPoint> p = evaluate(grid[i]);
    if (!p.ok()) return p.status();
    up.push_back({grid[i], *p});
    if (p->vpsnr_db > high_db) break;
  }
  if (up.front().point.vpsnr_db >= low_db) {
    for (int i = start - 1; i >= 0; --i) {
      absl::StatusOr<RdPoint> p = evaluate(grid[i]);
      if (!p.ok()) return p.status();
      down.push_back({grid[i], *p});
      if (p->vpsnr_db < low_db) break;
    }
  }
  std::reverse(down.begin(), down.end());
  down.insert(down.end(), up.begin(), up.end());
  return down;
}

std::vector<RdPoint> PointsOf(std::span<const SweepPoint> sweep) {
  std::vector<RdPoint> out;
  out.reserve(sweep.size());
  for (const SweepPoint& s : sweep) out.push_back(s.point);
  return out;
}

std::vector<double> LogSpaced(double lo, double hi, int n) {
  std::vector<double> out;
  if (n < 1) return out;
  if (n == 1) return {lo};
  for (int i = 0; i < n; ++i) {
    out.push_back(
        std::exp(std::log(lo) + (std::log(hi) - std::log(lo)) * i / (n - 1)));
  }
  out.back() = hi;
  return out;
}

}  // namespace mocast::bench

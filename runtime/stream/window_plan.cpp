#include "runtime/stream/window_plan.h"

#include <string>

#include "runtime/error.h"

namespace motus {

int64_t OfflinePlan::windows_for(int64_t total) const {
  if (total <= window) return 1;
  return 1 + (total - window + stride - 1) / stride;
}

double OfflinePlan::weight(int64_t k, int64_t f) const {
  if (k == 0 || blend <= 0) return 1.0;
  const int64_t i = f - start(k);
  if (i < 0) return 0.0;
  if (i >= blend) return 1.0;
  return static_cast<double>(i + 1) / (blend + 1);
}

void OfflinePlan::validate() const {
  if (window < 2 || stride < 1 || stride > window)
    throw ArgumentError("offline windowing", ": need 1 <= stride (" + std::to_string(stride) + ") <= window (" +
                                              std::to_string(window) + ")");
  if (blend < 0 || blend > overlap())
    throw ArgumentError("offline windowing", ": blend " + std::to_string(blend) + " exceeds the overlap " +
                                              std::to_string(overlap()));
}

double LivePlan::weight(int64_t k, int64_t f) const {
  if (k == 0 || blend <= 0) return 1.0;
  const int64_t i = f - commit_begin(k);
  if (i < 0) return 0.0;
  if (i >= blend) return 1.0;
  return static_cast<double>(i + 1) / (blend + 1);
}

void LivePlan::validate() const {
  auto bad = [](const std::string& what) { throw ArgumentError("live windowing", ": " + what); };
  if (context < 1) bad("context must be at least 1 frame (the window continues the previous output)");
  if (lookahead < 0) bad("lookahead must be >= 0");
  if (hop() < 1)
    bad("window " + std::to_string(window) + " leaves no new frames after context " + std::to_string(context) +
        " and lookahead " + std::to_string(lookahead));
  if (blend < 0 || blend > lookahead) bad("blend must be between 0 and the lookahead (" + std::to_string(lookahead) + ")");
  if (blend > hop()) bad("blend must not exceed the new frames per window (" + std::to_string(hop()) + ")");
}

}  // namespace motus

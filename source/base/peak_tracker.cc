#include <myocem/base/peak_tracker.h>

namespace myocem
{
  void PeakTracker::add(const double t, const double v)
  {
    // Samples (t0, v0), (t1, v1), (t, v): is the middle one the largest so far?
    if (n_samples >= 2 && v1 >= v0 && v1 >= v && v1 > best_raw)
      {
        best_raw = v1;
        // Parabola through three points, possibly unequally spaced.
        const double h0 = t1 - t0, h1 = t - t1;
        const double d0 = (v1 - v0) / h0, d1 = (v - v1) / h1;
        const double curvature = (d1 - d0) / (h0 + h1); // = a of a (x - x1)^2 + ...
        if (curvature < 0)
          {
            // v(x) = v1 + s (x - t1) + a (x - t1)^2 with the slope at t1:
            const double s     = d0 + curvature * h0;
            const double shift = -s / (2 * curvature);
            best_time          = t1 + shift;
            best_value         = v1 + s * shift + curvature * shift * shift;
          }
        else
          {
            best_time  = t1;
            best_value = v1;
          }
      }
    t0 = t1;
    v0 = v1;
    t1 = t;
    v1 = v;
    ++n_samples;
  }
} // namespace myocem

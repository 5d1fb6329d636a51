#ifndef MYOCEM_BASE_PEAK_TRACKER_H
#define MYOCEM_BASE_PEAK_TRACKER_H

#include <limits>
#include <vector>

namespace myocem
{
  /**
   * The maximum of a sampled signal and its time, refined by the parabola
   * through the largest sample and its two neighbours. Fed at every time
   * step (output rows are too coarse for a time of peak).
   */
  class PeakTracker
  {
  public:
    void add(double t, double value);

    /// Interpolated maximum and its time; NaN before three samples.
    double peak_value() const { return best_value; }
    double peak_time() const { return best_time; }

    /// Starts a new window (e.g. at the next stimulus pulse).
    void reset() { *this = PeakTracker(); }

    /// Its state as numbers (for a checkpoint), and back.
    std::vector<double> save() const { return {t0, t1, v0, v1, double(n_samples), best_raw, best_value, best_time}; }
    void                restore(const std::vector<double> &s)
    {
      t0 = s.at(0), t1 = s.at(1), v0 = s.at(2), v1 = s.at(3), n_samples = unsigned(s.at(4));
      best_raw = s.at(5), best_value = s.at(6), best_time = s.at(7);
    }

  private:
    double      t0 = 0, t1 = 0, v0 = 0, v1 = 0;
    unsigned    n_samples  = 0;
    double      best_raw   = -std::numeric_limits<double>::infinity();
    double      best_value = std::numeric_limits<double>::quiet_NaN();
    double      best_time  = std::numeric_limits<double>::quiet_NaN();
  };
} // namespace myocem

#endif

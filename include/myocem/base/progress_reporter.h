#ifndef MYOCEM_BASE_PROGRESS_REPORTER_H
#define MYOCEM_BASE_PROGRESS_REPORTER_H

#include <chrono>
#include <iosfwd>

namespace myocem
{
  /**
   * One-line progress report of a long run: simulated time, percent done,
   * wall time and estimated time left. Reports at most every few seconds and
   * only once the run has taken longer than that, so short runs stay quiet.
   * Only the rank that is given a stream reports.
   */
  class ProgressReporter
  {
  public:
    /// @p out: the stream to report to, or nullptr (other MPI ranks).
    ProgressReporter(std::ostream *out, double end_time_ms, double interval_s = 5.0);

    /// Call after every step with the simulated time reached.
    void update(double time_ms)
    {
      if (out != nullptr && ++calls % check_every == 0)
        maybe_report(time_ms);
    }

    /// Final line (only if anything was reported before).
    void finish(double time_ms);

  private:
    void maybe_report(double time_ms);

    std::ostream                         *out;
    double                                end_time;
    double                                interval;
    std::chrono::steady_clock::time_point start, last;
    unsigned long                         calls       = 0;
    unsigned long                         check_every = 64;
    bool                                  reported    = false;
  };
} // namespace myocem

#endif

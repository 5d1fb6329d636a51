#include <myocem/base/progress_reporter.h>

#include <cstdio>
#include <ostream>

namespace myocem
{
  ProgressReporter::ProgressReporter(std::ostream *out, const double end_time_ms,
                                     const double interval_s)
    : out(out)
    , end_time(end_time_ms)
    , interval(interval_s)
    , start(std::chrono::steady_clock::now())
    , last(start)
  {}

  void ProgressReporter::maybe_report(const double time_ms)
  {
    const auto   now  = std::chrono::steady_clock::now();
    const double wall = std::chrono::duration<double>(now - start).count();
    if (std::chrono::duration<double>(now - last).count() < interval)
      return;
    last              = now;
    reported          = true;
    const double done = end_time > 0 ? time_ms / end_time : 1.0;
    const double left = done > 0 ? wall * (1.0 - done) / done : 0.0;
    char         line[160];
    std::snprintf(line, sizeof(line),
                  "  t = %.4g ms of %.4g ms (%5.1f %%), wall %.1f s, about %.0f s left", time_ms,
                  end_time, 100.0 * done, wall, left);
    *out << line << std::endl;
  }

  void ProgressReporter::finish(const double time_ms)
  {
    if (out == nullptr || !reported)
      return;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    char         line[160];
    std::snprintf(line, sizeof(line), "  t = %.4g ms reached, wall %.1f s", time_ms, wall);
    *out << line << std::endl;
  }
} // namespace myocem

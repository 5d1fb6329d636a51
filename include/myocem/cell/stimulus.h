#ifndef MYOCEM_CELL_STIMULUS_H
#define MYOCEM_CELL_STIMULUS_H

#include <string>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace myocem
{
  class ParameterFile;
}

namespace myocem::cell
{
  /**
   * A stimulus protocol: rectangular current pulses (amplitude in uA/cm^2,
   * duration in ms) that start at the times of
   *  - a single twitch (one pulse at the start time),
   *  - a constant frequency (Hz) from the start time on, optionally a
   *    limited number of pulses,
   *  - a list of discharge times (ms) read from a text file (one number per
   *    line, # comments),
   *  - none (the cells rest).
   * Declared in `subsection Stimulus`.
   */
  class Stimulus
  {
  public:
    static void declare_parameters(dealii::ParameterHandler &prm);
    void        parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file);

    /// Stimulus current (uA/cm^2) at time @p t (ms).
    double current(double t) const;

    /// Whether a pulse acts at some time in [@p a, @p b) (ms).
    bool active_within(double a, double b) const;

    /// Pulse onset times (ms) up to @p end.
    std::vector<double> onsets(double end) const;

    double amplitude() const { return amplitude_uA_per_cm2; }
    double duration() const { return duration_ms; }

    /// A protocol set in code (tests): pulses at @p onset_times.
    static Stimulus from_times(double amplitude, double duration, std::vector<double> onset_times);

  private:
    double              amplitude_uA_per_cm2 = 0;
    double              duration_ms          = 0;
    std::vector<double> times; // sorted onset times (single twitch, discharge times)
    double              period_ms  = 0; // > 0: frequency protocol
    double              start_ms   = 0;
    int                 max_pulses = 0; // 0: no limit
  };
} // namespace myocem::cell

#endif

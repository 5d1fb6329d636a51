#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/cell/stimulus.h>

#include <deal.II/base/parameter_handler.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace myocem::cell
{
  void Stimulus::declare_parameters(dealii::ParameterHandler &prm)
  {
    prm.enter_subsection("Stimulus");
    prm.declare_entry("Amplitude", "150", dealii::Patterns::Double(0),
                      "Current density of a pulse, in uA/cm^2 (depolarizing).");
    prm.declare_entry("Pulse duration", "0.5", dealii::Patterns::Double(0), "Duration of a pulse, in ms.");
    prm.declare_entry("Protocol", "single twitch",
                      dealii::Patterns::Selection("single twitch|frequency|discharge times|none"),
                      "single twitch: one pulse at the start time; frequency: pulses at "
                      "`Frequency` from the start time on; discharge times: onset times read "
                      "from `Discharge times file`; none: no pulse, the cells rest (a single-cell "
                      "run that writes a rested state for `Cell model/Initial state file`).");
    prm.declare_entry("Start time", "0", dealii::Patterns::Double(0), "Onset of the first pulse, in ms.");
    prm.declare_entry("Frequency", "100", dealii::Patterns::Double(0),
                      "Stimulation frequency in Hz (protocol frequency).");
    prm.declare_entry("Number of pulses", "0", dealii::Patterns::Integer(0),
                      "Number of pulses of the frequency protocol; 0: no limit.");
    prm.declare_entry("Discharge times file", "", dealii::Patterns::FileName(),
                      "Text file with one onset time in ms per line (# starts a comment), "
                      "relative to the .prm file (protocol discharge times).");
    prm.leave_subsection();
  }

  void Stimulus::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    prm.enter_subsection("Stimulus");
    amplitude_uA_per_cm2     = prm.get_double("Amplitude");
    duration_ms              = prm.get_double("Pulse duration");
    const std::string protocol = prm.get("Protocol");
    const double      start    = prm.get_double("Start time");
    times.clear();
    if (protocol == "none")
      {} // no onsets: current() is 0 at every time
    else if (protocol == "single twitch")
      times.push_back(start);
    else if (protocol == "frequency")
      {
        const double frequency = prm.get_double("Frequency");
        const int    count     = prm.get_integer("Number of pulses");
        if (frequency <= 0)
          throw InputError(file.where("Stimulus/Frequency") +
                           "entry 'Stimulus/Frequency': must be > 0 Hz for protocol frequency");
        const double period = 1000.0 / frequency;
        if (duration_ms >= period)
          throw InputError(file.where("Stimulus/Pulse duration") +
                           "entry 'Stimulus/Pulse duration': a pulse must be shorter than the "
                           "period of the frequency (" + std::to_string(period) + " ms)");
        // Onsets are generated lazily up to any end time; keep the rule.
        period_ms  = period;
        max_pulses = count;
        start_ms   = start;
      }
    else
      {
        const std::string entry    = "Stimulus/Discharge times file";
        const std::string name     = prm.get("Discharge times file");
        if (name.empty())
          throw InputError(file.where(entry) + "entry '" + entry +
                           "': protocol discharge times needs a file");
        const std::string resolved = file.resolve_path(name);
        file.require_readable(entry, resolved);
        std::ifstream in(resolved);
        std::string   line;
        unsigned      number = 0;
        while (std::getline(in, line))
          {
            ++number;
            line = line.substr(0, line.find('#'));
            std::istringstream s(line);
            double             value;
            if (!(s >> value))
              {
                if (line.find_first_not_of(" \t\r") != std::string::npos)
                  throw InputError(resolved + ":" + std::to_string(number) +
                                   ": expected a discharge time in ms, found '" + line + "'");
                continue;
              }
            if (!std::isfinite(value) || value < 0)
              throw InputError(resolved + ":" + std::to_string(number) +
                               ": discharge times must be finite and >= 0 ms");
            times.push_back(value);
          }
        std::sort(times.begin(), times.end());
      }
    prm.leave_subsection();
  }

  Stimulus Stimulus::from_times(const double amplitude, const double duration, std::vector<double> onset_times)
  {
    Stimulus s;
    s.amplitude_uA_per_cm2 = amplitude;
    s.duration_ms          = duration;
    s.times                = std::move(onset_times);
    std::sort(s.times.begin(), s.times.end());
    return s;
  }

  double Stimulus::current(const double t) const
  {
    double onset = -1;
    if (period_ms > 0)
      {
        if (t < start_ms)
          return 0;
        const double k = std::floor((t - start_ms) / period_ms);
        if (max_pulses > 0 && k >= max_pulses)
          return 0;
        onset = start_ms + k * period_ms;
      }
    else
      {
        const auto it = std::upper_bound(times.begin(), times.end(), t);
        if (it == times.begin())
          return 0;
        onset = *(it - 1);
      }
    return (t >= onset && t < onset + duration_ms) ? amplitude_uA_per_cm2 : 0.0;
  }

  bool Stimulus::active_within(const double a, const double b) const
  {
    if (amplitude_uA_per_cm2 == 0 || duration_ms <= 0 || !(b > a))
      return false;
    if (period_ms > 0)
      {
        if (b <= start_ms)
          return false;
        // Pulses k whose onset is before b, back to those that end after a.
        for (double k = std::ceil((b - start_ms) / period_ms) - 1; k >= 0; --k)
          {
            const double onset = start_ms + k * period_ms;
            if (onset + duration_ms <= a)
              break;
            if ((max_pulses == 0 || k < max_pulses) && onset < b)
              return true;
          }
        return false;
      }
    for (auto it = std::lower_bound(times.begin(), times.end(), a - duration_ms); it != times.end() && *it < b; ++it)
      if (*it + duration_ms > a)
        return true;
    return false;
  }

  std::vector<double> Stimulus::onsets(const double end) const
  {
    if (period_ms <= 0)
      {
        std::vector<double> out;
        for (double t : times)
          if (t <= end)
            out.push_back(t);
        return out;
      }
    std::vector<double> out;
    for (int k = 0; max_pulses == 0 || k < max_pulses; ++k)
      {
        const double t = start_ms + k * period_ms;
        if (t > end)
          break;
        out.push_back(t);
      }
    return out;
  }
} // namespace myocem::cell

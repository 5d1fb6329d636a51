#include <myocem/base/input_error.h>
#include <myocem/cell/active_stress_calibration.h>
#include <myocem/cell/batch_runner.h>

#include <map>
#include <sstream>
#include <vector>

namespace myocem::cell
{
  namespace
  {
    std::size_t computed = 0;

    /// Follows the maximum of B over the calibration run.
    struct MaximumOfB
    {
      BatchRunner *run;
      unsigned     B;
      double       B_max, time_of_B_max;

      void step(const double t)
      {
        run->evaluate_outputs();
        if (run->output(B, 0) > B_max)
          {
            B_max         = run->output(B, 0);
            time_of_B_max = t;
          }
      }
      void window_done() {}
    };
  } // namespace

  std::size_t n_computed_calibrations()
  {
    return computed;
  }

  ActiveStressCalibration calibrate_active_stress(const CellModel &model, const TimeIntegrator::Scheme scheme,
                                                  const double dt, const double frequency_hz,
                                                  const double duration, const double amplitude,
                                                  const double pulse_duration, const unsigned max_step_halvings,
                                                  std::ostream *log)
  {
    // The key: everything the result depends on. B_rest and B_max do not
    // enter B, but they are parameters too; take them out of the key.
    std::vector<double> key = model.parameters();
    key[model.parameter_index("heidlauf_xb/B_rest")] = 0;
    key[model.parameter_index("heidlauf_xb/B_max")]  = 0;
    key.insert(key.end(), {static_cast<double>(scheme), dt, frequency_hz, duration, amplitude, pulse_duration,
                           static_cast<double>(max_step_halvings)});
    const std::vector<double> start = model.initial_state(); // the calibration starts from it
    key.insert(key.end(), start.begin(), start.end());
    static std::map<std::pair<std::string, std::vector<double>>, ActiveStressCalibration> cache;
    const auto id = std::make_pair(model.name(), key);
    if (const auto it = cache.find(id); it != cache.end())
      return it->second;

    const unsigned B      = model.output_index("B");
    const unsigned length = model.input_index("sarcomere length");
    BatchRunner    run(model, scheme, dt, 1);
    run.set_step_retry(max_step_halvings, 0, 0.1, log);
    run.batch().input(length, 0) = 2.4;
    run.evaluate_outputs();
    const double B_rest = run.output(B, 0);

    std::vector<double> onsets;
    for (double t = 0; t < duration; t += 1000.0 / frequency_hz)
      onsets.push_back(t);
    const auto tetanus = Stimulus::from_times(amplitude, pulse_duration, onsets);
    MaximumOfB maximum{&run, B, B_rest, 0.0};
    try
      {
        run.advance(duration, tetanus, maximum);
      }
    catch (const BatchFailure &e)
      {
        std::ostringstream where;
        where << "the calibration run of gamma (the maximum of B at " << frequency_hz << " Hz)";
        throw e.in(where.str());
      }
    const ActiveStressCalibration result{B_rest, maximum.B_max, maximum.time_of_B_max, run.step_halvings()};
    if (!(result.B_max > result.B_rest))
      throw RunError("the calibration run of '" + model.name() + "' did not raise B above its rest value");
    cache[id] = result;
    ++computed;
    return result;
  }

  void apply_calibration(CellModel &model, const ActiveStressCalibration &calibration)
  {
    model.set_parameter("heidlauf_xb/B_rest", calibration.B_rest);
    model.set_parameter("heidlauf_xb/B_max", calibration.B_max);
  }
} // namespace myocem::cell

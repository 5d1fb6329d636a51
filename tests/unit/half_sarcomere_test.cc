// The Heidlauf & Roehrle (2014) extension of the Shorten cross-bridge model.
#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/cell/time_integrator.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace myocem::cell;

namespace
{
  double output_at(const CellModel &model, const std::string &label, double l_S)
  {
    CellBatch batch(1, model.n_states(), model.n_inputs());
    batch.set_all(model.initial_state());
    batch.input(model.input_index("sarcomere length"), 0) = l_S;
    std::vector<double> out(model.n_outputs() * batch.ld());
    model.kernels().outputs(1, 0, batch.y(), batch.ld(), model.parameters().data(), batch.inputs(), out.data());
    return out[model.output_index(label) * batch.ld()];
  }
} // namespace

TEST(HalfSarcomere, ForceLengthRelation)
{
  CellModel model("shorten_2007_fast_heidlauf2014");
  EXPECT_NEAR(output_at(model, "Phi", 2.4), 1.0, 1e-14);
  EXPECT_NEAR(output_at(model, "Phi", 2.8), 1 - 0.25 * 0.16 - 1.2 * 0.0256, 1e-14); // 0.92928
  EXPECT_NEAR(output_at(model, "Phi", 2.8), 0.929, 5e-4);
  EXPECT_NEAR(output_at(model, "Phi", 2.0), output_at(model, "Phi", 2.8), 1e-14); // symmetric
  EXPECT_EQ(output_at(model, "Phi", 1.0), 0.0);                                      // clipped at 0
  // The polynomial as printed in eq. 3: 0.911 at 2.4 um, its maximum 0.933 near 2.19 um.
  model.set_parameter("heidlauf_xb/force_length_literal", 1);
  EXPECT_NEAR(output_at(model, "Phi", 2.4), 0.911, 5e-4);
  double best = 0, at = 0;
  for (double l = 1.8; l < 2.8; l += 1e-3)
    if (output_at(model, "Phi", l) > best)
      best = output_at(model, "Phi", l), at = l;
  EXPECT_NEAR(best, 0.933, 1e-3);
  EXPECT_NEAR(at, 2.19, 0.01);
}

TEST(HalfSarcomere, ReducesToShortenWithConstantRatesAndNoMotion)
{
  // nu = 1, theta = 0 and zero velocity: f_0 = f and g_0 = g, so every state
  // of the Shorten model follows the same trace (the A2 of a twitch here).
  CellModel extended("shorten_2007_fast_heidlauf2014");
  extended.set_parameter("heidlauf_xb/nu", 1.0);
  extended.set_parameter("heidlauf_xb/theta", 0.0);
  const CellModel base("shorten_2007_fast");
  const auto      stim = Stimulus::from_times(150, 0.5, {0.0});
  CellBatch       a(1, base.n_states(), base.n_inputs()), b(1, extended.n_states(), extended.n_inputs());
  a.set_all(base.initial_state());
  b.set_all(extended.initial_state());
  b.input(extended.input_index("sarcomere length"), 0) = 2.4;
  TimeIntegrator ia(base, TimeIntegrator::Scheme::heun, 1), ib(extended, TimeIntegrator::Scheme::heun, 1);
  const unsigned A2a = base.state_index("A2"), A2b = extended.state_index("A2");
  const double   dt  = 1e-4;
  double         worst = 0;
  for (int i = 0; i < 200000; ++i) // 20 ms, through the peak of A2
    {
      a.input(0, 0) = b.input(0, 0) = stim.current((i + 0.5) * dt);
      ia.step(a, i * dt, dt);
      ib.step(b, i * dt, dt);
      worst = std::max(worst, std::fabs(a.state(A2a, 0) - b.state(A2b, 0)));
    }
  EXPECT_LT(worst, 1e-12);
  EXPECT_GT(a.state(A2a, 0), 0.5); // the twitch did happen
  // The distortions stay at rest: x1 = 0, x2 = x0.
  EXPECT_NEAR(b.state(extended.state_index("x1"), 0), 0.0, 1e-12);
  EXPECT_NEAR(b.state(extended.state_index("x2"), 0), 0.05, 1e-12);
}

TEST(HalfSarcomere, CooperativityAndDistortionChangeTheRates)
{
  // With nu = 3.4 the attachment rate is larger than f wherever A2 > 0
  // (eq. 7); with theta > 0 detachment grows with the distortion (eq. 8).
  CellModel model("shorten_2007_fast_heidlauf2014");
  EXPECT_GT(output_at(model, "f_0", 2.4), model.parameter("razumova/f_o"));
  EXPECT_NEAR(output_at(model, "g_0", 2.4), model.parameter("razumova/g_o"), 1e-15); // x2 = x0
}

#include <myocem/cell/active_stress_calibration.h>

TEST(HalfSarcomere, CalibrationIsComputedOncePerModelAndCooperativity)
{
  CellModel      model("shorten_2007_fast_heidlauf2014");
  const auto     scheme = TimeIntegrator::Scheme::semi_implicit;
  const auto     before = n_computed_calibrations();
  const auto     a      = calibrate_active_stress(model, scheme, 2e-3, 100, 400, 150, 0.5);
  const auto     b      = calibrate_active_stress(model, scheme, 2e-3, 100, 400, 150, 0.5);
  EXPECT_EQ(n_computed_calibrations(), before + 1); // the second came from the cache
  EXPECT_EQ(a.B_max, b.B_max);
  // B(0,0) = [A2]_0 x0 of the initial state.
  EXPECT_NEAR(a.B_rest, model.initial_state()[model.state_index("A2")] * 0.05, 1e-15);
  // The fast model fatigues under 100 Hz: B peaks inside the run, near 230 ms.
  EXPECT_GT(a.time_of_B_max, 150);
  EXPECT_LT(a.time_of_B_max, 350);
  // Isometric, x2 stays x0, so theta does not change B(fs_max, 0); nu does.
  model.set_parameter("heidlauf_xb/theta", 2000);
  EXPECT_NEAR(calibrate_active_stress(model, scheme, 2e-3, 100, 400, 150, 0.5).B_max, a.B_max, 1e-12);
  model.set_parameter("heidlauf_xb/nu", 1.0);
  EXPECT_LT(calibrate_active_stress(model, scheme, 2e-3, 100, 400, 150, 0.5).B_max, 0.9 * a.B_max);
  // gamma vanishes at rest once calibrated.
  apply_calibration(model, a);
  EXPECT_NEAR(output_at(model, "gamma", 2.4), 0.0, 1e-15);
}

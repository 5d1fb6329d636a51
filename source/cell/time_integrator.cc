#include <myocem/base/input_error.h>
#include <myocem/cell/time_integrator.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace myocem::cell
{
  namespace
  {
    // One operation of the planned elimination or solves over a batch:
    // x /= l, or x -= l r (l from the factor, x and r from @p on_x / @p on_r).
    template <typename Operation>
    void apply(const Operation &op, double *on_x, const double *factor, const double *on_r,
               const std::size_t n, const std::size_t stride, const unsigned none)
    {
      double *MYOCEM_RESTRICT       x = on_x + op.target * stride;
      const double *MYOCEM_RESTRICT l = factor + op.left * stride;
      if (op.right == none)
        {
#pragma omp simd
          for (std::size_t q = 0; q < n; ++q)
            x[q] /= l[q];
        }
      else
        {
          const double *MYOCEM_RESTRICT r = on_r + op.right * stride;
#pragma omp simd
          for (std::size_t q = 0; q < n; ++q)
            x[q] -= l[q] * r[q];
        }
    }
  } // namespace

  std::string TimeIntegrator::scheme_names()
  {
    return "explicit euler|heun|rush larsen|semi implicit";
  }

  TimeIntegrator::Scheme TimeIntegrator::parse_scheme(const std::string &name)
  {
    if (name == "explicit euler")
      return Scheme::explicit_euler;
    if (name == "heun")
      return Scheme::heun;
    if (name == "rush larsen")
      return Scheme::rush_larsen;
    if (name == "semi implicit")
      return Scheme::semi_implicit;
    throw InputError("unknown time integration scheme '" + name + "'; known: " + scheme_names());
  }

  std::string TimeIntegrator::scheme_name(const Scheme scheme)
  {
    switch (scheme)
      {
        case Scheme::explicit_euler:
          return "explicit euler";
        case Scheme::heun:
          return "heun";
        case Scheme::rush_larsen:
          return "rush larsen";
        case Scheme::semi_implicit:
          return "semi implicit";
      }
    return "unknown";
  }

  unsigned TimeIntegrator::order(const Scheme scheme)
  {
    return (scheme == Scheme::heun || scheme == Scheme::semi_implicit) ? 2 : 1;
  }

  TimeIntegrator::TimeIntegrator(const CellModel &model, const Scheme scheme, const std::size_t n_cells,
                                 const Block which)
    : model(model)
    , scheme(scheme)
    , n_block(which == Block::adaptive ? model.kernels().n_adaptive_implicit : model.kernels().n_implicit)
    , block_states(which == Block::adaptive ? model.kernels().adaptive_implicit_states : model.kernels().implicit_states)
    , block_pattern(which == Block::adaptive ? model.kernels().adaptive_implicit_pattern
                                             : model.kernels().implicit_pattern)
    , block_kernel(which == Block::adaptive ? model.kernels().rhs_and_adaptive_jacobian
                                            : model.kernels().rhs_and_jacobian)
    , factor_kernel(which == Block::adaptive ? model.kernels().factorize_adaptive_implicit
                                             : model.kernels().factorize_implicit)
    , solve_kernel(which == Block::adaptive ? model.kernels().solve_adaptive_implicit : model.kernels().solve_implicit)
    , ld(((n_cells + 7) / 8) * 8)
    , k1(model.n_states() * ld)
    , k2(model.n_states() * ld)
    , jacobian(scheme == Scheme::semi_implicit ? model.n_states() * ld : 0)
    , block(scheme == Scheme::semi_implicit ? n_block * n_block * ld : 0)
    , y_stage((scheme == Scheme::heun || scheme == Scheme::semi_implicit) ? model.n_states() * ld : 0)
    , dt_cells(scheme == Scheme::semi_implicit ? ld : 0)
    , dt_update(scheme == Scheme::semi_implicit ? ld : 0)
  {
    if (scheme == Scheme::semi_implicit)
      plan_factorization();
  }

  void TimeIntegrator::step(CellBatch &batch, const double t, const double dt)
  {
    const GeneratedModel &m      = model.kernels();
    const std::size_t     n      = batch.n_cells();
    const std::size_t     stride = batch.ld();
    const std::size_t     total  = m.n_states * stride;
    const double         *p      = model.parameters().data();
    double *MYOCEM_RESTRICT y    = batch.y();
    double *MYOCEM_RESTRICT a    = k1.data();
    double *MYOCEM_RESTRICT b    = k2.data();

    switch (scheme)
      {
        case Scheme::explicit_euler:
          m.rhs(n, t, y, stride, p, batch.inputs(), a);
#pragma omp simd
          for (std::size_t i = 0; i < total; ++i)
            y[i] += dt * a[i];
          break;

        case Scheme::heun:
          {
            double *MYOCEM_RESTRICT ys = y_stage.data();
            m.rhs(n, t, y, stride, p, batch.inputs(), a);
#pragma omp simd
            for (std::size_t i = 0; i < total; ++i)
              ys[i] = y[i] + dt * a[i];
            m.rhs(n, t + dt, ys, stride, p, batch.inputs(), b);
#pragma omp simd
            for (std::size_t i = 0; i < total; ++i)
              y[i] += 0.5 * dt * (a[i] + b[i]);
            break;
          }

        case Scheme::rush_larsen:
          m.rhs_and_diagonal(n, t, y, stride, p, batch.inputs(), a, b);
#pragma omp simd
          for (std::size_t i = 0; i < total; ++i)
            {
              // y + f (exp(J dt) - 1) / J, written with expm1 and a guard for
              // J -> 0, where it tends to the Euler step y + f dt.
              const double z     = b[i] * dt;
              const bool   small = std::fabs(z) < 1e-8;
              const double phi   = small ? 1.0 + 0.5 * z : std::expm1(z) / (small ? 1.0 : z);
              y[i] += dt * a[i] * phi;
            }
          break;

        case Scheme::semi_implicit:
          std::fill(dt_cells.data(), dt_cells.data() + n, dt);
          rosenbrock(batch.n_cells(), batch.ld(), batch.y(), batch.inputs(), t, dt_cells.data(), nullptr, nullptr, 0);
          break;
      }
  }

  void TimeIntegrator::step_with_error(CellBatch &batch, const double t, const double *dt, const ErrorWeights &weights,
                                       double *error, const double shortest_rejected)
  {
    step_with_error(batch, 0, batch.n_cells(), t, dt, weights, error, shortest_rejected);
  }

  void TimeIntegrator::step_with_error(CellBatch &batch, const std::size_t first, const std::size_t count,
                                       const double t, const double *dt, const ErrorWeights &weights, double *error,
                                       const double shortest_rejected)
  {
    if (scheme != Scheme::semi_implicit)
      throw RunError("error-controlled cell steps need the semi implicit scheme, not " + scheme_name(scheme));
    if (first + count > batch.n_cells())
      throw RunError("cells " + std::to_string(first) + " to " + std::to_string(first + count) +
                     " stepped in a batch of " + std::to_string(batch.n_cells()));
    rosenbrock(count, batch.ld(), batch.y() + first, batch.inputs() + first, t, dt, &weights, error,
               shortest_rejected);
  }

  void TimeIntegrator::rosenbrock(const std::size_t n, const std::size_t stride, double *MYOCEM_RESTRICT y,
                                  const double *inputs, const double t, const double *MYOCEM_RESTRICT dt,
                                  const ErrorWeights *weights, double *MYOCEM_RESTRICT error,
                                  const double rejecting_above)
  {
    const GeneratedModel &m      = model.kernels();
    const double         *p      = model.parameters().data();
    // The scratch arrays are laid out with the batch's stride: it must fit.
    if (stride > ld)
      throw RunError("a batch of " + std::to_string(stride) + " cells per state array stepped by an integrator for " +
                     std::to_string(ld));
    double *MYOCEM_RESTRICT a    = k1.data();
    double *MYOCEM_RESTRICT b    = k2.data();
    // ROS2: W k1 = f(y), W k2 = f(y + dt k1) - 2 k1,
    // y += dt (3/2 k1 + 1/2 k2), W = I - gamma dt J~; dt per cell.
    constexpr double        gamma = 1.7071067811865475;
    const unsigned          mi    = n_block;
    double *MYOCEM_RESTRICT ys    = y_stage.data();
    double *MYOCEM_RESTRICT w     = jacobian.data();
    double *MYOCEM_RESTRICT B     = block.data();
    block_kernel(n, t, y, stride, p, inputs, a, w, B);
    // Diagonal part, fused with the first solve: outside the block
    // w <- 1 / (1 - c J_kk) and k1 = w f; the block's rows are solved
    // with the block below.
    for (unsigned k = 0; k < m.n_states; ++k)
      if (!in_block[k])
        {
          double *wk = w + k * stride, *ak = a + k * stride;
#pragma omp simd
          for (std::size_t q = 0; q < n; ++q)
            {
              wk[q] = 1.0 / (1.0 - gamma * dt[q] * wk[q]);
              ak[q] *= wk[q];
            }
        }
    // Block part: W = I - c J on the block, then its sparse LU in
    // place: the model's generated elimination (each cell's block in
    // registers), else the one planned in the constructor (unit lower
    // factor; one pass over the batch per operation).
    if (factor_kernel)
      {
        double *MYOCEM_RESTRICT gdt = dt_update.data();
#pragma omp simd
        for (std::size_t q = 0; q < n; ++q)
          gdt[q] = gamma * dt[q];
        factor_kernel(n, stride, gdt, B);
      }
    else
      {
        for (unsigned e : kernel_entries)
          {
            double    *We   = B + e * stride;
            const bool diag = e / mi == e % mi;
#pragma omp simd
            for (std::size_t q = 0; q < n; ++q)
              We[q] = (diag ? 1.0 : 0.0) - gamma * dt[q] * We[q];
          }
        for (unsigned e : unit_entries)
          std::fill(B + e * stride, B + e * stride + n, 1.0);
        for (unsigned e : fill_entries)
          std::fill(B + e * stride, B + e * stride + n, 0.0);
        for (const Operation &op : factorization)
          apply(op, B, B, B, n, stride, none);
      }
    solve_block(a, n, stride); // a = k1
    for (unsigned k = 0; k < m.n_states; ++k)
      {
        double       *ysk = ys + k * stride;
        const double *yk = y + k * stride, *ak = a + k * stride;
#pragma omp simd
        for (std::size_t q = 0; q < n; ++q)
          ysk[q] = yk[q] + dt[q] * ak[q];
      }
    m.rhs(n, t, ys, stride, p, inputs, b); // t unused by the models' right-hand sides
    for (unsigned k = 0; k < m.n_states; ++k)
      {
        double       *bk = b + k * stride;
        const double *ak = a + k * stride, *wk = w + k * stride;
        if (in_block[k])
#pragma omp simd
          for (std::size_t q = 0; q < n; ++q)
            bk[q] -= 2.0 * ak[q];
        else
#pragma omp simd
          for (std::size_t q = 0; q < n; ++q)
            bk[q] = (bk[q] - 2.0 * ak[q]) * wk[q];
      }
    solve_block(b, n, stride); // b = k2
    if (error)
      {
        // The embedded first-order solution is the linearly implicit Euler
        // step y + dt k1; the difference to ROS2 estimates the local error
        // of that step, dt/2 (k1 + k2), weighted per state by
        // atol_k + rtol |y_k| and reduced to the largest weighted state.
        std::fill(error, error + n, 0.0);
        const ErrorWeights &ew = *weights;
        for (unsigned k = 0; k < m.n_states; ++k)
          {
            const double *ak = a + k * stride, *bk = b + k * stride, *yk = y + k * stride;
            const double  atol = ew.absolute[k], rtol = ew.relative;
#pragma omp simd
            for (std::size_t q = 0; q < n; ++q)
              {
                const double e = std::fabs(0.5 * dt[q] * (ak[q] + bk[q])) / (atol + rtol * std::fabs(yk[q]));
                // fmax, not std::max: std::max returns a reference, and
                // GCC 12 then leaves this loop scalar (measured: half of
                // the error-controlled step's own passes).
                error[q] = std::fmax(error[q], e);
              }
          }
      }
    // A rejected cell (error above 1 with a step longer than
    // rejecting_above; none without an error estimate) keeps its state: its update is scaled by 0.
    const double *MYOCEM_RESTRICT h = dt;
    if (error && rejecting_above < std::numeric_limits<double>::infinity())
      {
        double *MYOCEM_RESTRICT kept = dt_update.data();
#pragma omp simd
        for (std::size_t q = 0; q < n; ++q)
          kept[q] = (error[q] <= 1 || dt[q] <= rejecting_above) ? dt[q] : 0.0;
        h = kept;
      }
    for (unsigned k = 0; k < m.n_states; ++k)
      {
        double       *yk = y + k * stride;
        const double *ak = a + k * stride, *bk = b + k * stride;
#pragma omp simd
        for (std::size_t q = 0; q < n; ++q)
          yk[q] += h[q] * (1.5 * ak[q] + 0.5 * bk[q]);
      }
  }

  std::vector<unsigned> TimeIntegrator::elimination_order(const std::vector<bool> &pattern, const unsigned mi)
  {
    // Greedy minimum fill: the next pivot is the remaining state whose
    // elimination creates the fewest new entries (ties: the fewest
    // operations, then the lowest index), on the pattern as it fills.
    // Symmetric permutations keep W's diagonal on the diagonal, so the
    // elimination still needs no pivoting.
    std::vector<bool>     nz = pattern;
    std::vector<bool>     done(mi, false);
    std::vector<unsigned> order;
    for (unsigned step = 0; step < mi; ++step)
      {
        unsigned      best = mi;
        unsigned long best_fill = 0, best_work = 0;
        for (unsigned k = 0; k < mi; ++k)
          if (!done[k])
            {
              unsigned long fill = 0, rows = 0, cols = 0;
              for (unsigned i = 0; i < mi; ++i)
                if (!done[i] && i != k && nz[i * mi + k])
                  {
                    ++rows;
                    for (unsigned j = 0; j < mi; ++j)
                      if (!done[j] && j != k && nz[k * mi + j] && !nz[i * mi + j])
                        ++fill;
                  }
              for (unsigned j = 0; j < mi; ++j)
                if (!done[j] && j != k && nz[k * mi + j])
                  ++cols;
              const unsigned long work = rows * (cols + 1);
              if (best == mi || fill < best_fill || (fill == best_fill && work < best_work))
                {
                  best      = k;
                  best_fill = fill;
                  best_work = work;
                }
            }
        done[best] = true;
        order.push_back(best);
        for (unsigned i = 0; i < mi; ++i)
          if (!done[i] && nz[i * mi + best])
            for (unsigned j = 0; j < mi; ++j)
              if (!done[j] && nz[best * mi + j])
                nz[i * mi + j] = true;
      }
    return order;
  }

  void TimeIntegrator::plan_factorization()
  {
    const GeneratedModel &m  = model.kernels();
    const unsigned        mi = n_block;
    std::vector<bool>     nz(mi * mi);
    in_block.assign(m.n_states, 0);
    for (unsigned r = 0; r < mi; ++r)
      in_block[block_states[r]] = 1;
    for (unsigned e = 0; e < mi * mi; ++e)
      {
        nz[e] = block_pattern[e] != 0;
        if (nz[e])
          kernel_entries.push_back(e);
        else if (e / mi == e % mi)
          unit_entries.push_back(e);
        nz[e] = nz[e] || e / mi == e % mi;
      }
    // Doolittle elimination on the pattern in the pivot order P (entries
    // keep their places in the block): L_ik = W_ik / U_kk, then
    // W_ij -= L_ik U_kj for the rows and columns not yet pivots, creating
    // fill-in where W_ij was zero. The order makes the fill small: for the
    // adaptive block of the Shorten models 12 entries instead of 131 in
    // the generated order, and a quarter of the operations.
    const std::vector<unsigned> P = elimination_order(nz, mi);
    for (unsigned k = 0; k < mi; ++k)
      for (unsigned a = k + 1; a < mi; ++a)
        {
          const unsigned i = P[a], p = P[k];
          if (!nz[i * mi + p])
            continue;
          factorization.push_back({i * mi + p, p * mi + p, none});
          for (unsigned b = k + 1; b < mi; ++b)
            {
              const unsigned j = P[b];
              if (!nz[p * mi + j])
                continue;
              if (!nz[i * mi + j])
                {
                  nz[i * mi + j] = true;
                  fill_entries.push_back(i * mi + j);
                }
              factorization.push_back({i * mi + j, i * mi + p, p * mi + j});
            }
        }
    // Forward substitution in pivot order with the unit lower factor (the
    // entries (i, j) with j pivoted before i), back substitution in reverse
    // order with the upper one.
    const unsigned *S = block_states;
    for (unsigned a = 1; a < mi; ++a)
      for (unsigned b = 0; b < a; ++b)
        if (nz[P[a] * mi + P[b]])
          forward.push_back({S[P[a]], P[a] * mi + P[b], S[P[b]]});
    for (unsigned a = mi; a-- > 0;)
      {
        const unsigned i = P[a];
        for (unsigned b = a + 1; b < mi; ++b)
          if (nz[i * mi + P[b]])
            backward.push_back({S[i], i * mi + P[b], S[P[b]]});
        backward.push_back({S[i], i * mi + i, none});
      }
  }

  void TimeIntegrator::solve_block(double *MYOCEM_RESTRICT v, const std::size_t n,
                                   const std::size_t stride) const
  {
    const double *MYOCEM_RESTRICT B = block.data();
    if (solve_kernel)
      {
        solve_kernel(n, stride, B, v);
        return;
      }
    // Forward substitution with the unit lower factor, then back
    // substitution with the upper one, on the rows of the block.
    for (const auto *ops : {&forward, &backward})
      for (const Operation &op : *ops)
        apply(op, v, B, v, n, stride, none);
  }
} // namespace myocem::cell

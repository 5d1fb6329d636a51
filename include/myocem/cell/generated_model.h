#ifndef MYOCEM_CELL_GENERATED_MODEL_H
#define MYOCEM_CELL_GENERATED_MODEL_H

// The interface between myocem and the C++ that its CellML code generator
// writes (source/cell/codegen). Kept free of other headers so that generated
// models, built in the tree or as a user's shared library, compile fast.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#if defined(__GNUC__)
#  define MYOCEM_RESTRICT __restrict__
#  define MYOCEM_ALWAYS_INLINE __attribute__((always_inline)) inline
#else
#  define MYOCEM_RESTRICT
#  define MYOCEM_ALWAYS_INLINE inline
#endif

namespace myocem::cell
{
  /// 2^k for a whole number k in [-1022, 1023], as kernel_exp needs it.
  MYOCEM_ALWAYS_INLINE double kernel_pow2(const double k)
  {
    // 2^k: k + 1023 is put into the low mantissa bits by adding 1.5 * 2^52
    // (exact, k is a whole number), and the shift by 52 moves it into the
    // exponent field, dropping the sign, exponent and top mantissa bits of
    // the sum. Only a bit cast, a 64-bit shift and a multiplication: AVX2
    // has them, while a double -> int64 conversion needs AVX-512DQ and
    // without it keeps GCC from vectorizing the whole kernel loop
    // (measured: 713 instead of about 150 ns per Heun cell-step on AVX2).
    const double  shifted = k + (1023.0 + 6755399441055744.0);
    std::uint64_t bits;
    std::memcpy(&bits, &shifted, sizeof bits);
    bits <<= 52;
    double scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return scale;
  }

  /**
   * exp for the generated kernels: Cody–Waite reduction x = k ln 2 + r,
   * |r| <= ln 2 / 2, Taylor polynomial of degree 13 for e^r (truncation
   * below 2e-16) and 2^k from the exponent bits. Relative error below
   * 4e-16 (2 ulp) on [-708, 709], where the argument is clamped. Inline and
   * branch-free, so that the compiler vectorizes it inside the kernel's loop:
   * a call of glibc's vector exp makes every live vector register spill.
   * (Written with * and +, which GCC contracts to FMA: std::fma keeps GCC
   * 12 from if-converting the kernels' selects.) Always inlined: in the
   * largest kernel (the adaptive block's Jacobian of the extended Shorten
   * models) GCC's inlining limits otherwise left calls in the loop, which
   * then ran scalar, at ten times the cost per cell.
   */
  MYOCEM_ALWAYS_INLINE double kernel_exp(double x)
  {
    x              = std::fmin(std::fmax(x, -708.0), 709.0);
    const double k = std::nearbyint(x * 1.4426950408889634);
    const double r = (x - k * 6.93147180369123816490e-01) - k * 1.90821492927058770002e-10;
    double       p = 2.08767569878680989792e-09; // 1/12!
    p              = p * r + 2.50521083854417187751e-08;
    p              = p * r + 2.75573192239858906526e-07;
    p              = p * r + 2.75573192239858906526e-06;
    p              = p * r + 2.48015873015873015873e-05;
    p              = p * r + 1.98412698412698412698e-04;
    p              = p * r + 1.38888888888888888889e-03;
    p              = p * r + 8.33333333333333333333e-03;
    p              = p * r + 4.16666666666666666667e-02;
    p              = p * r + 1.66666666666666666667e-01;
    p              = p * r + 0.5;
    p              = p * r + 1.0;
    p              = p * r + 1.0;
    return p * kernel_pow2(k);
  }

  /// A state with a role (Vm, Ca1, A1, A2, D2, ...) and its index.
  struct StateRole
  {
    const char *role;
    unsigned    index;
  };

  /**
   * Kernels over a batch of n_cells cells stored as structure of arrays:
   * state k of cell c is y[k * ld + c], input k of cell c is inputs[k * ld + c]
   * (input 0 is the stimulus current in uA/cm^2), and likewise for the
   * results. `parameters` holds the model's overridable constants.
   */
  using RhsKernel = void (*)(std::size_t n_cells, double t, const double *y, std::size_t ld,
                             const double *parameters, const double *inputs, double *dydt);
  /// Right-hand side and the diagonal of its Jacobian, d f_k / d y_k.
  using RhsDiagonalKernel = void (*)(std::size_t n_cells, double t, const double *y,
                                     std::size_t ld, const double *parameters,
                                     const double *inputs, double *dydt, double *jac_diag);
  /// Right-hand side, the diagonal of its Jacobian and the block of the
  /// Jacobian of the implicit states: jac_block[(i * m + j) * ld + c] =
  /// d f_{S_i} / d y_{S_j} with S = implicit_states, m = n_implicit, written
  /// only where implicit_pattern is 1.
  using RhsJacobianKernel = void (*)(std::size_t n_cells, double t, const double *y,
                                     std::size_t ld, const double *parameters,
                                     const double *inputs, double *dydt, double *jac_diag,
                                     double *jac_block);
  /// The LU factorization of a block of W = I - gamma_dt J~ in place:
  /// jac_block holds the kernel's entries of the block (where its pattern
  /// is 1) and gets the factors (unit lower factor below the diagonal,
  /// upper above, the reciprocals of the pivots on it) at the entries that
  /// the factorization fills. gamma_dt: per cell.
  using BlockFactorKernel = void (*)(std::size_t n_cells, std::size_t ld, const double *gamma_dt,
                                     double *jac_block);
  /// Solves with those factors for the block's rows of the state arrays
  /// @p v (state k of cell c at v[k * ld + c]), in place.
  using BlockSolveKernel = void (*)(std::size_t n_cells, std::size_t ld, const double *factors, double *v);
  /// Output 0 is the ionic current I_ion (uA/cm^2), without stimulus.
  using OutputKernel = void (*)(std::size_t n_cells, double t, const double *y, std::size_t ld,
                                const double *parameters, const double *inputs, double *outputs);

  /// Everything the generator knows of one model.
  struct GeneratedModel
  {
    const char *name;
    const char *description;
    const char *source_file;

    unsigned           n_states;
    const char *const *state_names;
    const char *const *state_units;
    const double      *initial_state;

    unsigned           n_parameters;
    const char *const *parameter_names;
    const char *const *parameter_units;
    const double      *parameter_defaults;

    unsigned           n_inputs;
    const char *const *input_names;
    const char *const *input_units;

    unsigned           n_outputs;
    const char *const *output_names;
    const char *const *output_units;

    unsigned         n_state_roles;
    const StateRole *state_roles;

    unsigned membrane_capacitance_parameter;

    /// States that the semi-implicit scheme couples implicitly (role map
    /// key `implicit`); may be none.
    unsigned             n_implicit;
    const unsigned      *implicit_states;
    /// m x m, row-major: 1 where d f_{S_i} / d y_{S_j} is not structurally
    /// zero. The kernel writes jac_block only there.
    const unsigned char *implicit_pattern;

    RhsKernel         rhs;
    RhsDiagonalKernel rhs_and_diagonal;
    RhsJacobianKernel rhs_and_jacobian;
    OutputKernel      outputs;

    /// The block of the adaptive 0D steps (role map key `adaptive
    /// implicit`): the implicit states first, then the added ones; the
    /// kernel writes the right-hand side, the diagonal and this block. The
    /// ordinary block and kernel if the model adds none.
    unsigned             n_adaptive_implicit;
    const unsigned      *adaptive_implicit_states;
    const unsigned char *adaptive_implicit_pattern;
    RhsJacobianKernel    rhs_and_adaptive_jacobian;

    /// The eliminations of the two blocks in straight-line code per cell,
    /// in the pivot order of minimum fill (null for an empty block; the
    /// integrator then plans the elimination itself).
    BlockFactorKernel factorize_implicit;
    BlockSolveKernel  solve_implicit;
    BlockFactorKernel factorize_adaptive_implicit;
    BlockSolveKernel  solve_adaptive_implicit;
  };

  /// Adds a model to the registry (called by generated code when loaded).
  bool register_generated_model(const GeneratedModel &model);
} // namespace myocem::cell

#endif

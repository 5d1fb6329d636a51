#ifndef MYOCEM_MECHANICS_QUASI_STATIC_SOLVER_H
#define MYOCEM_MECHANICS_QUASI_STATIC_SOLVER_H

#include <myocem/mechanics/material.h>

#include <deal.II/base/tensor.h>
#include <deal.II/base/timer.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/vector.h>

#include <iosfwd>
#include <string>
#include <vector>

namespace myocem::mechanics
{
  /**
   * Quasi-static finite elasticity of an incompressible, transversely
   * isotropic box (div P = 0, no inertia), mixed displacement–pressure
   * (Taylor–Hood Q2–Q1) on hexahedra, following step-44's notation:
   *
   *   R_u = ∫ F (S(C) − p J C⁻¹) : ∇δu dV = 0,   R_p = −∫ (J − 1) δp dV = 0,
   *
   * Newton–Raphson with the consistent tangent from automatic
   * differentiation (Sacado) of the cell residual, a backtracking line
   * search on the residual norm, and a sparse direct solve (UMFPACK; the
   * pressure block of the tangent is zero, so the system is indefinite).
   *
   * The box [0, L] x [0, W] x [0, H] (cm) has the fibers along x. Boundary
   * conditions of the paper's experiments: on both end faces (x = 0, x = L)
   * only the displacement along the fibers is prescribed (0 and (λ − 1) L),
   * and the normal displacement vanishes on the faces y = 0 and z = 0
   * (symmetry). This version is serial; MPI comes with the coupled model.
   */
  class QuasiStaticSolver
  {
  public:
    struct Parameters
    {
      double   length = 4, width = 2, height = 2; ///< cm
      unsigned cells_x = 4, cells_y = 2, cells_z = 2;
      double   newton_tolerance = 1e-10; ///< on the residual, relative to the first one of a load step
      unsigned max_newton_iterations = 30;
      /// false: the paper's conditions (end faces constrain u_x only,
      /// symmetry on y = 0 and z = 0); true: both end faces fully clamped
      /// (a non-homogeneous solution).
      bool clamped_ends = false;
      /// Keep a factorization while it still reduces the residual tenfold
      /// per iteration (modified Newton); false: full Newton, quadratic.
      bool reuse_factorization = true;
    };

    QuasiStaticSolver(const Material &material, const Parameters &p);

    /// Moves the end face to stretch @p lambda (from the current state) and
    /// solves; returns the Newton iterations. Throws RunError if Newton fails.
    unsigned solve_stretch(double lambda, std::ostream *log = nullptr);

    /// Reaction force along the fibers on the end face x = L, from the
    /// assembled residual without constraints (kPa cm^2).
    double reaction_force() const;
    /// The same on the face x = 0 (equal and opposite at equilibrium).
    double reaction_force_at_start() const;
    /// Reaction force over the initial cross-section: nominal stress, kPa.
    double nominal_stress() const { return reaction_force() / (parameters.width * parameters.height); }

    /// max |J − 1| over the quadrature points.
    double max_volume_change() const;
    std::size_t n_dofs() const { return dof_handler.n_dofs(); }

    /// Writes the deformed body for ParaView (use Warp By Vector on u):
    /// displacement u (cm), pressure p (kPa), and per cell the averages of
    /// J, the fiber stretch and the Cauchy stress (kPa).
    void write_vtu(const std::string &filename) const;

    /// Times assembly, factorization and solves in @p timer's sections
    /// ("assemble tangent", "assemble residual", "factorize", "solve").
    void set_timer(dealii::TimerOutput *t) { timer = t; }

    /// A uniform normalized active stress gamma (until the coupling exists).
    void set_active_stress(double gamma) { active = gamma; }

  private:
    void   setup();
    void   make_constraints(double end_displacement);
    /// Assembles the tangent and the residual; with @p constrained false,
    /// only the residual, without constraints (for reaction forces).
    void   assemble(bool with_matrix);
    double residual_norm() const;
    /// Sum of the residual's axial components on a face: its reaction force.
    double face_reaction(unsigned boundary_id) const;

    const Material                   &material;
    Parameters                        parameters;
    dealii::Triangulation<3>          triangulation;
    dealii::FESystem<3>               fe;
    dealii::DoFHandler<3>             dof_handler;
    dealii::AffineConstraints<double> constraints; ///< homogeneous, for Newton updates
    dealii::SparsityPattern           sparsity;
    dealii::SparseMatrix<double>      tangent;
    dealii::Vector<double>            solution, residual, update;
    mutable dealii::Vector<double>    unconstrained_residual;
    std::vector<double>               x_of_axial_dofs; ///< reference x of each dof of u_x (NaN for others)
    double                            active = 0;
    double                            lambda = 1;
    dealii::TimerOutput              *timer  = nullptr;
  };
} // namespace myocem::mechanics

#endif

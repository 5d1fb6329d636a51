#ifndef MYOCEM_MECHANICS_QUASI_STATIC_SOLVER_H
#define MYOCEM_MECHANICS_QUASI_STATIC_SOLVER_H

#include <myocem/io/vtu_writer.h>
#include <myocem/mechanics/material.h>

#include <deal.II/base/index_set.h>
#include <deal.II/base/point.h>
#include <deal.II/base/tensor.h>
#include <deal.II/base/timer.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <mpi.h>

#include <functional>
#include <map>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace dealii
{
  class ParameterHandler;
  class SolverControl;
  template <int dim>
  class Quadrature;
} // namespace dealii

namespace myocem
{
  class ParameterFile;
}

namespace myocem::mechanics
{
  struct ElementVectors;
  struct FusiformMuscle;

  class BlockPreconditioner;
  class BlockTangent;
  class DisplacementMultigrid;

  class SparseDirectSolver;

  /**
   * Quasi-static finite elasticity of incompressible, transversely isotropic
   * muscle tissue (div P = 0, no inertia), mixed displacement–pressure
   * (Taylor–Hood Q2–Q1) on hexahedra, in step-44's notation
   *
   *   R_u = ∫ F (S(C) − p J C⁻¹) : ∇δu dV − ∫ t0 · δu dA = 0,
   *   R_p = −∫ (J − 1) δp dV = 0,
   *
   * on a parallel::distributed::Triangulation with Trilinos matrices and
   * vectors. Newton–Raphson with the consistent tangent (dP/dF by Sacado at
   * each quadrature point, contracted with the shape gradients), a
   * backtracking line search on |R|, and either
   *  - a sparse direct solve (Amesos: KLU, or MUMPS in parallel), the
   *    factorization kept while it still reduces |R| tenfold per iteration;
   *  - or GMRES with a block upper-triangular preconditioner: AMG on the
   *    displacement block (the rigid-body modes as near null space) and the
   *    lumped pressure mass matrix scaled by 1/μ for the Schur complement (of
   *    an incompressible solid spectrally close to −M_p/μ).
   * The pressure block of the tangent is zero, so step-44's condensation and
   * CG do not apply.
   *
   * The specimen's axis is x: the fibers run mostly along x and the end
   * faces (boundary ids `start face`, `end face`) are normal to it. On the
   * end faces only u_x is prescribed (the paper's Section 3.2), or the end
   * face carries a force along x (dead load, isotonic contraction); the
   * normal displacement vanishes on two lateral symmetry faces (normals y
   * and z). Optionally both end faces are fully clamped. The body is a box
   * [0, L] x [0, W] x [0, H] (cm, colorized ids 0 x = 0, 1 x = L, 2 y = 0,
   * 3 y = W, 4 z = 0, 5 z = H) or a Gmsh mesh with these ids as physical
   * surface tags.
   */
  class QuasiStaticSolver
  {
  public:
    enum class LinearSolver
    {
      direct,
      iterative
    };

    /// The iterative solver's stand-in for the Schur complement B K^-1 B^T.
    enum class SchurApproximation
    {
      pressure_mass,           ///< M_p / μ, lumped: exact for a homogeneous isotropic state
      least_squares_commutator ///< (B D^-1 B^T)^-1 B D^-1 K D^-1 B^T (B D^-1 B^T)^-1, D = |diag(K)|
    };

    /// The iterative solver's preconditioner of the displacement block K.
    enum class DisplacementPreconditioner
    {
      algebraic_multigrid, ///< a Trilinos ML V-cycle (smoothed aggregation, rigid-body modes)
      geometric_multigrid  ///< a V-cycle on the levels of the uniformly refined mesh (Galerkin coarse operators)
    };

    struct Parameters
    {
      std::string mesh_file; ///< Gmsh .msh (cm); empty: the box below
      double      length = 4, width = 2, height = 2; ///< cm
      unsigned    cells_x = 4, cells_y = 2, cells_z = 2;
      unsigned    global_refinements = 0; ///< of a mesh file
      unsigned    box_refinements    = 0; ///< of the box of cells_x x cells_y x cells_z
      unsigned    start_face = 0, end_face = 1, symmetry_face_y = 2, symmetry_face_z = 4; ///< boundary ids
      /// Extra work of a cell for the p4est partition, in units of a cell's
      /// own 3D work (e.g. the fiber nodes it holds); empty: every cell
      /// weighs the same.
      std::function<double(const dealii::Triangulation<3>::cell_iterator &)> extra_cell_work;
      /// a0(X), normalized by the solver; constant (1, 0, 0) if empty.
      std::function<dealii::Tensor<1, 3>(const dealii::Point<3> &)> fiber_direction;
      /// a0 at all quadrature points of a rank at once, collective (a field
      /// spread over the ranks, such as a Laplace potential's); if set, it
      /// replaces fiber_direction.
      std::function<std::vector<dealii::Tensor<1, 3>>(const std::vector<dealii::Point<3>> &)> fiber_directions;
      /// Where extra_cell_work and fiber_direction come from fibers that a
      /// rank knows only near its own cells (fibers::FiberCatalog::
      /// localize()): called, collectively, with the mesh before they are
      /// asked for, and again with attempt 1, 2, ... (a wider margin) while
      /// fibers_beyond() says, on some rank, that a search went beyond the
      /// fibers it knew. Empty: they know every fiber.
      std::function<void(const dealii::Triangulation<3> &, unsigned attempt)> localize_fibers;
      std::function<bool()>                                                    fibers_beyond;
      /// a0 per hexahedron of the mesh file (its `$ElementData`); if set, it
      /// replaces fiber_direction, every cell taking its coarse cell's value.
      std::shared_ptr<const ElementVectors> element_fiber_directions;
      /// Materials of physical volumes (material ids); the others take the
      /// solver's material. The first material's reference pressure is the
      /// common one: each other material's stress is shifted by
      /// −(p0_m − p0) C⁻¹, a redefinition of the hydrostatic pressure of an
      /// incompressible material, so that the reference state is stress-free
      /// with one continuous pressure field.
      std::map<unsigned, std::shared_ptr<const Material>> volume_materials;
      /// The built-in fusiform muscle instead of the box (Geometry/Shape).
      std::shared_ptr<const FusiformMuscle> fusiform;
      double   newton_tolerance      = 1e-10; ///< on |R|, relative to the first one of a load step (or 1)
      /// false: newton_tolerance is relative to max(1, |R| at the start of
      /// the load step); true: to max(1, F), F the larger axial reaction of
      /// the two end faces at the start of the load step (kPa cm^2), so
      /// that a better starting point does not tighten the criterion.
      bool     tolerance_on_force_level = false;
      unsigned max_newton_iterations = 30;
      /// false: the paper's conditions (end faces constrain u_x only,
      /// symmetry faces); true: both end faces fully clamped (non-homogeneous).
      bool clamped_ends = false;
      /// Keep a factorization (or preconditioner) while it still reduces the
      /// residual tenfold per iteration, also across load steps (modified
      /// Newton); false: a new tangent every iteration, quadratic.
      bool         reuse_factorization = true;
      /// A kept factorization is renewed once an iteration reduces |R| by
      /// less than this factor.
      double       refactorization_threshold = 0.3;
      LinearSolver linear_solver       = LinearSolver::direct;
      std::string  direct_solver       = "Amesos_Mumps"; ///< an Amesos package
      double       linear_tolerance    = 1e-8;         ///< GMRES, relative to |rhs|
      /// GMRES only as far as Newton needs (Eisenstat & Walker's second
      /// forcing term, at most largest_linear_tolerance, at least
      /// linear_tolerance); false:
      /// every solve to linear_tolerance.
      bool         adaptive_linear_tolerance = true;
      double       largest_linear_tolerance  = 0.1; ///< the adaptive tolerance's loosest value
      /// GMRES measures its residual with the pressure (incompressibility)
      /// rows times this, kPa/cm (the Newton residual counts them once);
      /// 0: automatic, 4 with the pressure mass, 1 with the commutator
      /// (pressure_row_weight()).
      double       pressure_residual_weight  = 0;
      /// Q2-P1 with a discontinuous linear pressure instead of Taylor-Hood Q2-Q1.
      bool         discontinuous_pressure = false;
      SchurApproximation schur_approximation = SchurApproximation::least_squares_commutator;
      /// The least-squares commutator's AMG V-cycles on B D^-1 B^T per
      /// application of its inverse (a stationary iteration: the
      /// preconditioner stays linear).
      unsigned     commutator_cycles = 1;
      DisplacementPreconditioner displacement_preconditioner = DisplacementPreconditioner::algebraic_multigrid;
      /// Geometric multigrid's smoothing and residuals with its level
      /// matrices in 3 x 3 float blocks (mechanics::NodeBlockMatrix: some
      /// a fifth of the bytes per product, the symmetric level matrices
      /// stored by their upper blocks); false: Epetra's double matrices.
      bool         single_precision_smoothing = true;
      /// A diagnostic of the iterative solver (benchmarks only, not a .prm
      /// entry): the displacement block of the preconditioner solved exactly
      /// (MUMPS) instead of by one AMG V-cycle, so that the GMRES iterations
      /// that remain are those of the Schur complement approximation alone.
      bool         exact_displacement_block = false;
      /// A diagnostic like the one above: the least-squares commutator's
      /// B D^-1 B^T solved exactly (MUMPS) instead of by its V-cycles.
      bool         exact_commutator_poisson = false;
    };

    /// Declares subsection "Mechanics" (solver) and the geometry entries of
    /// subsection "Geometry"; parse() reads them back.
    /// The defaults of Newton's stopping test, which differ by study: tight
    /// on the initial residual where a few load steps are compared with
    /// closed forms (passive stretch), on the force level where every
    /// millisecond of a twitch is a load step (muscle).
    struct NewtonDefaults
    {
      const char *tolerance = "1e-10";
      const char *reference = "initial residual";
    };
    static void declare_parameters(dealii::ParameterHandler &prm, const NewtonDefaults &newton);
    static void declare_parameters(dealii::ParameterHandler &prm) { declare_parameters(prm, NewtonDefaults()); }
    static Parameters parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file);

    /// The reference mesh of @p p (box, fusiform or mesh file, with its
    /// refinements) in @p mesh (empty): what the solver's triangulation is
    /// made of, e.g. for the mesh of a Laplace potential.
    static void make_reference_mesh(const Parameters &p, dealii::Triangulation<3, 3> &mesh);

    QuasiStaticSolver(const Material &material, const Parameters &p, MPI_Comm comm = MPI_COMM_WORLD);
    ~QuasiStaticSolver();

    /// Moves the end face to stretch @p lambda of the specimen's length and
    /// solves; returns the Newton iterations. Throws RunError if Newton fails.
    unsigned solve_stretch(double lambda, std::ostream *log = nullptr);
    /// solve_stretch() from the current stretch with retry: a load step
    /// whose Newton iteration fails is done again from its start as two of
    /// half the increment, nested up to @p max_halvings times (counted in
    /// @p halvings); if the smallest still fails, the solver is back at its
    /// last converged state and the NumericalFailure is passed on.
    unsigned solve_stretch_with_retry(double lambda, unsigned max_halvings, std::ostream *log = nullptr,
                                      unsigned *halvings = nullptr);
    /// The same with the end face's axial displacement in cm. Newton starts
    /// from the current solution with the change of the end displacement
    /// spread linearly along x, or, with @p spread_end_change false, from
    /// the current solution as it is (after extrapolate()).
    unsigned solve_end_displacement(double u_end, std::ostream *log = nullptr, bool spread_end_change = true);
    /// The solution (u, p) of the last load step or state restored, the
    /// locally owned entries only (the layout extrapolate() takes).
    const dealii::TrilinosWrappers::MPI::Vector &owned_solution() const { return solution; }
    /// A predictor for the next load step: solution += factor (solution -
    /// @p previous), the linear extrapolation in time from two solutions a
    /// step apart (factor: the next step's size over the last one's).
    void extrapolate(const dealii::TrilinosWrappers::MPI::Vector &previous, double factor);
    /// Releases u_x of the end face and loads it with the axial force @p
    /// force (kPa cm², a dead load spread uniformly over its initial area).
    unsigned solve_end_force(double force, std::ostream *log = nullptr);

    /// Reaction force along x on the end face, from the assembled residual
    /// without constraints, summed over all ranks (kPa cm² = 0.1 N).
    double reaction_force() const;
    /// The same on the start face (equal and opposite at equilibrium).
    double reaction_force_at_start() const;
    /// Initial area of the end face, cm².
    double cross_section() const { return end_area; }
    /// Initial extent along x, cm.
    double specimen_length() const { return x_max - x_min; }
    /// Reaction force over the initial cross-section: nominal stress, kPa.
    double nominal_stress() const { return reaction_force() / end_area; }
    /// Mean axial displacement of the end face, cm.
    double end_displacement() const;

    /// max |J − 1| over the quadrature points of all ranks.
    double                          max_volume_change() const;
    dealii::types::global_dof_index n_dofs() const { return dof_handler.n_dofs(); }
    /// Newton iterations and factorizations (or preconditioner setups) so far.
    unsigned n_factorizations() const { return factorizations; }
    /// GMRES iterations so far (iterative linear solver).
    unsigned n_linear_iterations() const { return linear_iterations; }
    /// Linear solves so far (one per Newton iteration).
    unsigned n_linear_solves() const { return linear_solves; }
    /// Load steps whose inexact Newton (adaptive GMRES tolerance) failed
    /// and that were taken again with every solve to the linear tolerance.
    unsigned n_inexact_failures() const { return inexact_failures; }
    /// Geometric multigrid's levels whose smoothing ran on float blocks at
    /// the latest preconditioner set-up (0 without geometric multigrid).
    unsigned n_float_multigrid_levels() const;
    /// Of those, the levels stored by their blocks above the diagonal, the
    /// level matrix having been found symmetric.
    unsigned n_mirrored_multigrid_levels() const;
    /// The weight of the pressure rows in GMRES's residual (kPa/cm):
    /// Parameters::pressure_residual_weight, or for 0 the automatic one.
    double pressure_row_weight() const
    {
      if (parameters.pressure_residual_weight > 0)
        return parameters.pressure_residual_weight;
      return parameters.schur_approximation == SchurApproximation::pressure_mass ? 4.0 : 1.0;
    }
    /// Sets the two counts above (a restart from a checkpoint: those of the
    /// run up to it).
    void set_linear_counts(const unsigned iterations, const unsigned solves)
    {
      linear_iterations = iterations;
      linear_solves     = solves;
    }

    /// The displacement-pressure state and the end-face condition, in
    /// memory (to branch a run). The next solve after a restore factorizes
    /// anew; call renew_factorization() when saving too, and the branches
    /// take identical Newton paths.
    struct State
    {
      dealii::TrilinosWrappers::MPI::Vector solution;
      double                                end_u = 0, traction = 0;
      bool                                  end_free = false;
    };
    State save_state() const { return {solution, end_u, traction, end_free}; }
    void  restore_state(const State &state);
    void  renew_factorization() { factorized = false; }

    /// A uniform normalized active stress gamma.
    void set_active_stress(double gamma);
    /// gamma(X) at the reference position of each quadrature point.
    void set_active_stress(const std::function<double(const dealii::Point<3> &)> &gamma);
    /// Reference positions of the quadrature points of the locally owned
    /// cells, cell after cell: the order of set_active_stress_at_points().
    const std::vector<dealii::Point<3>> &quadrature_points() const { return q_points; }
    /// The quadrature of every cell (quadrature_points() are its points
    /// mapped to the locally owned cells, in the order of the active cells).
    const dealii::Quadrature<3> &get_cell_quadrature() const;
    void set_active_stress_at_points(const std::vector<double> &gamma);
    /// gamma that depends on the fiber stretch lambda_f at each point within
    /// the load step, linearized: gamma + slope (lambda_f - lambda_ref);
    /// with @p non_negative, max(0, that), whose stretch sensitivity is 0
    /// where it is clipped.
    void set_active_stress_at_points(const std::vector<double> &gamma, const std::vector<double> &slope,
                                     const std::vector<double> &lambda_ref, bool non_negative = false);
    /// The fiber stretch lambda_f = |F a0| at the quadrature points (order of quadrature_points()).
    std::vector<double> fiber_stretch_at_points() const;

    /// The mesh, the dofs (u in components 0–2, p in 3) and the ghosted
    /// solution, for evaluations at material points.
    const dealii::parallel::distributed::Triangulation<3> &get_triangulation() const { return triangulation; }
    const dealii::DoFHandler<3>                           &get_dof_handler() const { return dof_handler; }
    const dealii::TrilinosWrappers::MPI::Vector           &current_solution() const { return ghosted; }
    MPI_Comm                                               get_communicator() const { return comm; }

    /// This rank's part of the body for ParaView (Warp By Vector on u): u
    /// (cm) and p (kPa) at the points, and per cell the averages of J, the
    /// fiber stretch, gamma and the Cauchy stress (kPa); for io::PolylineSeries.
    io::PolylineData body_output() const;

    /// Times the solver's phases in @p timer's sections ("assemble tangent",
    /// "assemble residual", "factorize", "solve").
    void set_timer(dealii::TimerOutput *t) { timer = t; }

  private:
    void     setup();
    /// Whether the mesh keeps its levels, for geometric multigrid.
    bool     multigrid_levels() const;
    void     make_constraints(double end_displacement, bool end_free);
    /// The (boundary id, displacement component) pairs on which the Newton
    /// updates are zero.
    std::vector<std::pair<dealii::types::boundary_id, unsigned>> zero_update_faces() const;
    unsigned newton(const std::string &what, std::ostream *log);
    /// @p inexact: GMRES to the adaptive tolerance (if the parameters ask
    /// for it); false: every solve to the linear tolerance.
    unsigned newton_iterations(const std::string &what, std::ostream *log, bool reuse, bool inexact);
    /// Assembles the residual (always) and the tangent.
    void   assemble(bool with_matrix);
    void   assemble_pressure_mass();
    double residual_norm() const { return residual.l2_norm(); }
    void   factorize();
    /// GMRES to |b - A x| <= relative_tolerance |b| (the direct solvers ignore it).
    void   solve_linear(dealii::TrilinosWrappers::MPI::Vector &x, const dealii::TrilinosWrappers::MPI::Vector &b,
                        double relative_tolerance);
    double face_reaction(unsigned boundary_id) const;
    void   update_ghosts();
    /// gamma at quadrature point @p point as a function of C (see set_active_stress_at_points()).
    ADNumber active_stress(const dealii::Tensor<2, 3, ADNumber> &C, std::size_t point) const;
    double   active_stress_value(const dealii::Tensor<2, 3> &C, std::size_t point) const;
    /// The first Piola-Kirchhoff stress P(F) = F (S(C) - p J C^-1) (kPa) at
    /// a quadrature point, and with the tangent dP/dF.
    dealii::Tensor<2, 3> first_piola(const dealii::Tensor<2, 3> &F, double p, std::size_t point) const;
    void first_piola_with_tangent(const dealii::Tensor<2, 3> &F, double p, std::size_t point,
                                  dealii::Tensor<2, 3> &P, dealii::Tensor<4, 3> &A) const;

    const Material                                 &material;
    Parameters                                      parameters;
    MPI_Comm                                        comm;
    dealii::parallel::distributed::Triangulation<3> triangulation;
    dealii::FESystem<3>                             fe;
    dealii::DoFHandler<3>                           dof_handler;
    dealii::IndexSet                                owned, relevant, owned_u, owned_p;
    dealii::types::global_dof_index                 n_u = 0;
    dealii::AffineConstraints<double>               constraints; ///< homogeneous, for Newton updates
    /// The whole tangent (direct solver); K alone (iterative solver).
    dealii::TrilinosWrappers::SparseMatrix          tangent, tangent_uu;
    /// B^T alone (owned u rows, p columns numbered from 0), iterative solver:
    /// with K, the tangent it applies (BlockTangent) and its preconditioner's.
    dealii::TrilinosWrappers::SparseMatrix          tangent_up;
    dealii::TrilinosWrappers::MPI::Vector           solution, ghosted, residual, unconstrained_residual;
    std::vector<double>                             lumped_pressure_mass; ///< owned p dofs, scaled 1/μ; only for SchurApproximation::pressure_mass
    /// The 6 rigid-body motions at the owned u dofs: AMG's near null space.
    std::vector<std::vector<double>>                rigid_body_modes;
    std::vector<std::pair<dealii::types::global_dof_index, double>> axial_dofs; ///< owned u_x dofs, reference x
    std::vector<dealii::Point<3>>                   q_points;
    std::vector<dealii::Tensor<1, 3>>               q_fiber_direction;
    std::vector<const Material *>                   q_material;       ///< per quadrature point
    std::vector<double>                             q_pressure_shift; ///< p0 of its material − p0 of the solver's, kPa
    /// S of the material at @p point, with its pressure shift.
    template <typename Number>
    dealii::Tensor<2, 3, Number> material_stress(const dealii::Tensor<2, 3, Number> &C, std::size_t point,
                                                 const Number &gamma) const;
    std::vector<double>                             q_gamma, q_gamma_slope, q_lambda_ref;
    bool                                            q_gamma_non_negative = false;
    std::vector<dealii::types::global_dof_index>    end_face_axial_dofs; ///< owned, for the end displacement
    double                                          end_area = 0, x_min = 0, x_max = 0;
    double                                          traction = 0; ///< on the end face, kPa
    double                                          end_u    = 0; ///< prescribed end displacement, cm
    bool                                            end_free = false;
    std::unique_ptr<SparseDirectSolver>             direct; ///< kept with its analysis of the pattern
    std::unique_ptr<BlockPreconditioner>            preconditioner;
    /// The iterative solver's operator from K and B^T, with its work vectors (made once).
    std::unique_ptr<BlockTangent>                   block_tangent;
    std::unique_ptr<DisplacementMultigrid>          multigrid; ///< DisplacementPreconditioner::geometric_multigrid
    bool                                            factorized     = false;
    unsigned                                        factorizations = 0, linear_iterations = 0, linear_solves = 0;
    unsigned                                        inexact_failures = 0;
    dealii::TimerOutput                            *timer          = nullptr;
  };
} // namespace myocem::mechanics

#endif

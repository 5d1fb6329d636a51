// mechanics::QuasiStaticSolver: its parameters, the mesh, the finite
// elements and dofs, the boundary conditions, the state and the queries of
// the solution (reaction force, end displacement, volume change); the
// assembly, the solvers and the output are in the quasi_static_*.cc beside it.
#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/mechanics/fusiform_muscle.h>
#include <myocem/mechanics/gmsh_element_data.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include "block_preconditioner.h"
#include "block_tangent.h"
#include "displacement_multigrid.h"
#include "sparse_direct_solver.h"
#include "quasi_static_common.h"

#include <deal.II/base/function_parser.h>
#include <deal.II/base/function.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_renumbering.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_dgp.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_in.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/solver_gmres.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_solver.h>
#include <deal.II/lac/trilinos_sparsity_pattern.h>
#include <deal.II/numerics/vector_tools.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <map>
#include <ostream>
#include <sstream>
namespace myocem::mechanics
{
  using namespace dealii;
  using namespace internal;

  namespace
  {
    /// Q1 (Taylor-Hood) or discontinuous P1 (Q2-P1, per-cell incompressibility).
    std::unique_ptr<FiniteElement<3>> pressure_element(const bool discontinuous)
    {
      if (discontinuous)
        return std::make_unique<FE_DGP<3>>(1);
      return std::make_unique<FE_Q<3>>(1);
    }
  } // namespace

  void QuasiStaticSolver::declare_parameters(ParameterHandler &prm, const NewtonDefaults &newton)
  {
    prm.enter_subsection("Geometry");
    prm.declare_entry("Length", "4", Patterns::Double(0), "Of the box along the fibers (x), cm.");
    prm.declare_entry("Width", "2", Patterns::Double(0), "Of the box in y, cm.");
    prm.declare_entry("Height", "2", Patterns::Double(0), "Of the box in z, cm.");
    prm.declare_entry("Cells", "4, 2, 2", Patterns::List(Patterns::Integer(1), 3, 3),
                      "Hexahedra of the box along x, y, z (Taylor-Hood Q2-Q1 elements).");
    prm.declare_entry("Box refinements", "0", Patterns::Integer(0, 6),
                      "Times the box of Cells is refined as a whole (each halves the cells in every "
                      "direction): 6 x 1 x 1 Cells refined 2 times are the 24 x 4 x 4 hexahedra of Cells "
                      "24, 4, 4, with the levels that geometric multigrid needs (Mechanics/Displacement "
                      "block preconditioner).");
    prm.declare_entry("Boundary conditions", "sliding ends", Patterns::Selection("sliding ends|clamped ends"),
                      "sliding ends: the paper's (end faces constrain the displacement along the fibers "
                      "only, symmetry on the two symmetry faces; a homogeneous stretch is exact); clamped "
                      "ends: both end faces fully fixed (non-homogeneous).");
    prm.declare_entry("Mesh file", "", Patterns::FileName(),
                      "A Gmsh .msh file (coordinates in cm, hexahedra) relative to the .prm file; empty: the "
                      "box of Length x Width x Height with Cells (or the Shape). Its physical surface tags are "
                      "the boundary ids below, its physical volume tags the material ids (Material/Models by "
                      "volume).");
    prm.declare_entry("Mesh file refinements", "0", Patterns::Integer(0, 4),
                      "Times the Mesh file's hexahedra are refined as a whole (each into 8; straight edges, "
                      "the fiber direction field taken from the file's hexahedron): the levels that "
                      "geometric multigrid needs (Mechanics/Displacement block preconditioner).");
    prm.declare_entry("Shape", "box", Patterns::Selection("box|fusiform"),
                      "Without a mesh file: box (Length x Width x Height) or fusiform, the built-in spindle "
                      "with tendons of subsection Fusiform (volume tags 1 muscle, 2 tendon; surface tags 0 "
                      "origin, 1 insertion, 2 free surface).");
    prm.enter_subsection("Fusiform");
    prm.declare_entry("Belly length", "6", Patterns::Double(0), "L, cm: the muscle between the tendons.");
    prm.declare_entry("Tendon length", "1", Patterns::Double(0), "T, cm, at each end (0: no tendons).");
    prm.declare_entry("Belly radius", "1", Patterns::Double(0), "r_b, cm, at the middle.");
    prm.declare_entry("Tendon radius", "0.3", Patterns::Double(0),
                      "r_t, cm: the tendons' and the belly's at its ends; r(s) = r_t + (r_b - r_t) cos^2(pi s / L).");
    prm.declare_entry("Cells along", "8", Patterns::Integer(1),
                      "Coarse cells along the length (at least one per tendon), before the refinements.");
    prm.declare_entry("Cells across refinements", "1", Patterns::Integer(0, 4),
                      "Refinements of the whole mesh (5 cells per section times 4 per refinement, and twice "
                      "the cells along), on the curved surface; they are the levels of geometric multigrid.");
    prm.declare_entry("Bend radius", "0", Patterns::Double(0),
                      "cm; 0: straight; > 0: the curved variant, the centerline bent on a circle of this radius.");
    prm.leave_subsection();
    prm.declare_entry("Start face id", "0", Patterns::Integer(0, 255), "Boundary id of the end face at small x (u_x = 0).");
    prm.declare_entry("End face id", "1", Patterns::Integer(0, 255),
                      "Boundary id of the end face at large x (prescribed u_x, velocity or force).");
    prm.declare_entry("Symmetry face ids", "2, 4", Patterns::List(Patterns::Integer(0, 255), 2, 2),
                      "Boundary ids of the two lateral faces with zero normal displacement: normal y, normal z.");
    prm.declare_entry("Fiber direction source", "constant", Patterns::Selection("constant|function|mesh field"),
                      "Where the referential fiber direction a0(X) comes from: constant: `Fiber direction`; "
                      "function: `Fiber direction function` of the reference position; mesh field: the "
                      "`$ElementData` view `Fiber direction field` of the Mesh file, one direction per "
                      "hexahedron. (The muscle study takes a0 from its fibers unless `Muscle/Fiber direction "
                      "from fibers` is false.)");
    prm.declare_entry("Fiber direction", "1, 0, 0", Patterns::List(Patterns::Double(), 3, 3),
                      "The referential fiber direction a0 (normalized), constant over the body.");
    prm.declare_entry("Fiber direction function", "1; 0; 0", Patterns::Anything(),
                      "a0 as three expressions in x, y, z (reference coordinates, cm), separated by "
                      "semicolons (deal.II's FunctionParser, e.g. `1; 0.2*y; 0`); normalized at every point.");
    prm.declare_entry("Fiber direction field", "fiber_direction", Patterns::Anything(),
                      "Name of the 3-component `$ElementData` view of the Mesh file (MSH 2.2 ASCII) that "
                      "holds a0 per hexahedron.");
    prm.leave_subsection();
    prm.enter_subsection("Mechanics");
    prm.declare_entry("Newton tolerance", newton.tolerance, Patterns::Double(0),
                      "Newton stops when |R| (kPa cm^2) falls below this times the Newton tolerance reference. "
                      "The muscle study's default, 1e-6 on the force level, moves the fig10 key figures by at "
                      "most 1e-5 relative against 1e-10 on the initial residual (the passive stretch study's "
                      "default), with a third of the Newton iterations (doc/performance.md).");
    prm.declare_entry("Newton tolerance reference", newton.reference,
                      Patterns::Selection("initial residual|force level"),
                      "What the Newton tolerance is relative to: initial residual, max(1, |R| at the start of "
                      "the load step); force level, max(1, F) with F the larger axial reaction force of the "
                      "two end faces at the start of the load step (kPa cm^2): a predictor that starts "
                      "closer to the solution then saves iterations instead of tightening the criterion "
                      "(doc/performance.md).");
    prm.declare_entry("Maximum Newton iterations", "30", Patterns::Integer(1), "Per load step.");
    prm.declare_entry("Linear solver", "direct", Patterns::Selection("direct|iterative"),
                      "direct: sparse LU (Amesos), best up to some 10^5 dofs; iterative: GMRES with a block "
                      "upper-triangular preconditioner, an AMG V-cycle (rigid-body modes as near null space) "
                      "on the displacement block and the Schur complement approximation below (iteration "
                      "counts and timings in doc/scaling.md).");
    prm.declare_entry("Direct solver package", "Amesos_Mumps", Patterns::Selection("Amesos_Mumps|Amesos_Klu"),
                      "Amesos_Mumps: distributed multifrontal LU (3x faster than KLU here on one rank); "
                      "Amesos_Klu: serial LU on rank 0.");
    prm.declare_entry("Linear tolerance", "1e-8", Patterns::Double(0),
                      "GMRES residual reduction: of every solve, or the tightest one with an adaptive "
                      "linear tolerance.");
    prm.declare_entry("Adaptive linear tolerance", "true", Patterns::Bool(),
                      "Inexact Newton for the iterative solver: each GMRES solve only as accurate as the "
                      "Newton iteration needs (Eisenstat and Walker's second forcing term, between the "
                      "linear tolerance and the largest adaptive linear tolerance). The converged state is "
                      "the same, the Newton test judges it. With tendons (a stiff volume beside the soft "
                      "muscle) its loose solves can spoil the Newton path; a load step whose inexact "
                      "Newton fails is taken again with every solve to the linear tolerance, but turning "
                      "it off there saves the failed try (doc/mechanics.md).");
    prm.declare_entry("Largest adaptive linear tolerance", "0.1", Patterns::Double(0, 1),
                      "The loosest GMRES residual reduction of an adaptive linear tolerance. A kept tangent "
                      "(Reuse factorization) reduces |R| by up to the refactorization threshold per Newton "
                      "iteration, so a tighter solve buys no faster convergence: 0.1 took 13-25 % less time "
                      "than 1e-2 (doc/scaling.md).");
    prm.declare_entry("Pressure residual weight", "automatic", Patterns::Anything(),
                      "automatic, or a number from 0.01 to 100: the iterative solver's GMRES measures its "
                      "residual with the pressure (incompressibility) rows times this, in kPa/cm (the Newton "
                      "residual counts them once). A converged solve has the same solution; an inexact one "
                      "(Adaptive linear tolerance) stops only once the volume constraint is met the closer. "
                      "automatic: 4 with the pressure mass for the Schur complement, which is poor in the "
                      "active state (a fifth to a third fewer Newton iterations and about half the renewals of "
                      "the tangent at peak activation, with either pressure element), 1 with the least squares "
                      "commutator, for which more is slower (doc/scaling.md).");
    prm.declare_entry("Schur complement approximation", "least squares commutator",
                      Patterns::Selection("pressure mass|least squares commutator"),
                      "The iterative solver's stand-in for the Schur complement B K^-1 B^T. pressure mass: "
                      "the lumped pressure mass matrix over mu, exact for a homogeneous isotropic state; "
                      "least squares commutator: (B D^-1 B^T)^-1 B D^-1 K D^-1 B^T (B D^-1 B^T)^-1 with "
                      "D = |diag(K)|, built from the tangent, two AMG V-cycles on B D^-1 B^T per application "
                      "(iteration counts in doc/scaling.md).");
    prm.declare_entry("Commutator V-cycles", "1", Patterns::Integer(1, 20),
                      "The least-squares commutator's AMG V-cycles on B D^-1 B^T each time its inverse is "
                      "applied (twice per GMRES iteration), as a stationary iteration. One V-cycle does not "
                      "resolve that wide-stencil operator on fine meshes, which matters for tight linear "
                      "tolerances (113 k dofs, solves to 1e-8: 43.6 GMRES iterations per solve with one, 20.9 "
                      "with four); with the adaptive linear tolerance more cycles saved GMRES iterations but "
                      "not time (doc/scaling.md).");
    prm.declare_entry("Displacement block preconditioner", "algebraic multigrid",
                      Patterns::Selection("algebraic multigrid|geometric multigrid"),
                      "The iterative solver's V-cycle on the displacement block K. algebraic multigrid: "
                      "Trilinos ML, smoothed aggregation with the rigid-body modes; geometric multigrid: "
                      "the levels of a mesh refined as a whole (Geometry/Box refinements, Mesh file "
                      "refinements or Fusiform/Cells across refinements), Galerkin coarse operators P^T K P, Chebyshev-"
                      "Jacobi smoothing, a direct solve on the coarse mesh (iteration counts in "
                      "doc/scaling.md).");
    prm.declare_entry("Multigrid smoother precision", "single", Patterns::Selection("single|double"),
                      "Geometric multigrid's level matrices for its Chebyshev smoothing and residuals, and "
                      "the finest one for the least-squares commutator's product with K. single: copies in "
                      "3 x 3 blocks of floats, a symmetric matrix by its blocks on and above the diagonal, "
                      "which a sparse product reads at a fifth of the bytes (GMRES's own product, from "
                      "double blocks, and the coarse solve stay in double precision; the GMRES counts hardly "
                      "change, doc/scaling.md); double: the double-precision matrices themselves.");
    prm.declare_entry("Pressure element", "Q1", Patterns::Selection("Q1|P1 discontinuous"),
                      "Q1: Taylor-Hood Q2-Q1 (the original work); P1 discontinuous: Q2-P1, incompressible "
                      "in the mean of every cell. With P1 discontinuous, the pressure mass for the Schur "
                      "complement and geometric multigrid on the displacement block keep the GMRES counts "
                      "nearly constant as the mesh is refined, at peak activation too (doc/scaling.md).");
    prm.declare_entry("Reuse factorization", "true", Patterns::Bool(),
                      "Keep the factorization (or the preconditioner) while it still reduces the residual "
                      "tenfold per iteration, also across load steps; false: full Newton.");
    prm.leave_subsection();
  }

  namespace
  {
    /// a0(X) from three FunctionParser expressions in x, y, z; InputError
    /// prefixed by @p where if they do not parse.
    std::function<Tensor<1, 3>(const Point<3> &)> parse_direction_function(const std::string &expressions,
                                                                         const std::string &where)
    {
      auto function = std::make_shared<FunctionParser<3>>(3);
      try
        {
          function->initialize("x,y,z", expressions, {});
          Vector<double> probe(3); // muparser parses at the first evaluation
          function->vector_value(Point<3>(), probe);
        }
      catch (const std::exception &e)
        {
          throw InputError(where + "entry 'Fiber direction function': '" + expressions +
                           "' is not three expressions in x, y, z separated by semicolons");
        }
      return [function](const Point<3> &x) {
        Vector<double> v(3);
        function->vector_value(x, v);
        return Tensor<1, 3>({v[0], v[1], v[2]});
      };
    }
  } // namespace

  QuasiStaticSolver::Parameters QuasiStaticSolver::parse_parameters(ParameterHandler &prm, const ParameterFile &file)
  {
    Parameters p;
    prm.enter_subsection("Geometry");
    p.length         = prm.get_double("Length");
    p.width          = prm.get_double("Width");
    p.height         = prm.get_double("Height");
    const auto cells = Utilities::split_string_list(prm.get("Cells"));
    p.cells_x        = std::stoi(cells[0]);
    p.cells_y        = std::stoi(cells[1]);
    p.cells_z        = std::stoi(cells[2]);
    p.box_refinements = prm.get_integer("Box refinements");
    p.clamped_ends   = prm.get("Boundary conditions") == "clamped ends";
    if (!prm.get("Mesh file").empty())
      {
        p.mesh_file = file.resolve_path(prm.get("Mesh file"));
        file.require_readable("Geometry/Mesh file", p.mesh_file);
      }
    p.global_refinements = prm.get_integer("Mesh file refinements");
    file.check(p.global_refinements == 0 || !p.mesh_file.empty(), "Geometry/Mesh file refinements",
               "refines a Mesh file only: must be 0 without one");
    file.check(p.box_refinements == 0 || (p.mesh_file.empty() && prm.get("Shape") == "box"),
               "Geometry/Box refinements", "refines the box only: must be 0 with a Mesh file or another Shape");
    if (prm.get("Shape") == "fusiform")
      {
        file.check(p.mesh_file.empty(), "Geometry/Shape", "must be box when a `Mesh file` is given");
        auto shape = std::make_shared<FusiformMuscle>();
        prm.enter_subsection("Fusiform");
        shape->belly_length  = prm.get_double("Belly length");
        shape->tendon_length = prm.get_double("Tendon length");
        shape->belly_radius  = prm.get_double("Belly radius");
        shape->tendon_radius = prm.get_double("Tendon radius");
        shape->cells_along   = prm.get_integer("Cells along");
        shape->refinements   = prm.get_integer("Cells across refinements");
        shape->bend_radius   = prm.get_double("Bend radius");
        prm.leave_subsection();
        p.fusiform          = shape;
        const std::string f = "Geometry/Fusiform/";
        file.check(p.fusiform->belly_length > 0, f + "Belly length", "must be > 0");
        file.check(p.fusiform->belly_radius > 0, f + "Belly radius", "must be > 0");
        file.check(p.fusiform->tendon_radius > 0 && p.fusiform->tendon_radius <= p.fusiform->belly_radius,
                   f + "Tendon radius", "must be > 0 and at most the belly radius");
        file.check(p.fusiform->cells_along >= (p.fusiform->tendon_length > 0 ? 3u : 1u), f + "Cells along",
                   "must be at least 3 with tendons (one cell per tendon, one for the belly)");
        file.check(p.fusiform->bend_radius == 0 ||
                     p.fusiform->bend_radius * M_PI > p.fusiform->belly_length + 2 * p.fusiform->tendon_length,
                   f + "Bend radius", "must be 0 or bend the muscle by less than half a circle");
        file.check(p.fusiform->bend_radius == 0 || p.fusiform->bend_radius > p.fusiform->belly_radius,
                   f + "Bend radius", "must be larger than the belly radius");
      }
    p.start_face    = prm.get_integer("Start face id");
    p.end_face      = prm.get_integer("End face id");
    const auto sym  = Utilities::split_string_list(prm.get("Symmetry face ids"));
    p.symmetry_face_y = std::stoi(sym[0]);
    p.symmetry_face_z = std::stoi(sym[1]);
    const auto a    = Utilities::split_string_list(prm.get("Fiber direction"));
    Tensor<1, 3> a0({std::stod(a[0]), std::stod(a[1]), std::stod(a[2])});
    file.check(a0.norm() > 0, "Geometry/Fiber direction", "must not be zero");
    a0 /= a0.norm();
    p.fiber_direction    = [a0](const Point<3> &) { return a0; };
    const auto source    = prm.get("Fiber direction source");
    if (source == "function")
      p.fiber_direction = parse_direction_function(prm.get("Fiber direction function"),
                                                   file.where("Geometry/Fiber direction function"));
    else if (source == "mesh field")
      {
        if (p.mesh_file.empty())
          throw InputError(file.where("Geometry/Fiber direction source") +
                           "entry 'Fiber direction source': a mesh field needs a `Mesh file`");
        p.element_fiber_directions = std::make_shared<const ElementVectors>(
          read_gmsh_element_vectors(p.mesh_file, prm.get("Fiber direction field")));
      }
    prm.leave_subsection();
    prm.enter_subsection("Mechanics");
    p.newton_tolerance      = prm.get_double("Newton tolerance");
    p.tolerance_on_force_level = prm.get("Newton tolerance reference") == "force level";
    p.max_newton_iterations = prm.get_integer("Maximum Newton iterations");
    p.linear_solver         = prm.get("Linear solver") == "direct" ? LinearSolver::direct : LinearSolver::iterative;
    p.direct_solver         = prm.get("Direct solver package");
    p.linear_tolerance      = prm.get_double("Linear tolerance");
    p.adaptive_linear_tolerance = prm.get_bool("Adaptive linear tolerance");
    p.largest_linear_tolerance  = prm.get_double("Largest adaptive linear tolerance");
    if (const auto weight = prm.get("Pressure residual weight"); weight != "automatic")
      {
        std::size_t end = 0;
        try
          {
            p.pressure_residual_weight = std::stod(weight, &end);
          }
        catch (const std::exception &)
          {
            end = 0;
          }
        file.check(end > 0 && end == weight.size() && p.pressure_residual_weight >= 0.01 &&
                     p.pressure_residual_weight <= 100,
                   "Mechanics/Pressure residual weight", "must be automatic or a number from 0.01 to 100");
      }
    p.reuse_factorization   = prm.get_bool("Reuse factorization");
    p.discontinuous_pressure = prm.get("Pressure element") == "P1 discontinuous";
    p.schur_approximation    = prm.get("Schur complement approximation") == "pressure mass"
                                 ? SchurApproximation::pressure_mass
                                 : SchurApproximation::least_squares_commutator;
    p.commutator_cycles           = prm.get_integer("Commutator V-cycles");
    p.single_precision_smoothing  = prm.get("Multigrid smoother precision") == "single";
    p.displacement_preconditioner = prm.get("Displacement block preconditioner") == "geometric multigrid"
                                      ? DisplacementPreconditioner::geometric_multigrid
                                      : DisplacementPreconditioner::algebraic_multigrid;
    prm.leave_subsection();
    file.check(p.newton_tolerance > 0, "Mechanics/Newton tolerance", "must be > 0");
    file.check(p.start_face != p.end_face, "Geometry/End face id", "must differ from the start face id");
    p.volume_materials = create_volume_materials(prm, file);
    // A mesh file or shape: read now, so that a mesh without hexahedra, the
    // end faces or the volumes of the materials is refused before anything
    // is written.
    if (!p.mesh_file.empty() || p.fusiform || !p.volume_materials.empty())
      {
        Triangulation<3> mesh;
        try
          {
            make_reference_mesh(p, mesh);
          }
        catch (const InputError &e)
          {
            const std::string entry = p.fusiform ? "Geometry/Shape" : "Geometry/Mesh file";
            throw InputError(file.where(entry) + "entry '" + entry + "': " + e.what());
          }
        const auto ids = mesh.get_boundary_ids();
        for (const auto &[entry, id] : {std::pair<std::string, unsigned>{"Geometry/Start face id", p.start_face},
                                        std::pair<std::string, unsigned>{"Geometry/End face id", p.end_face}})
          file.check(std::find(ids.begin(), ids.end(), id) != ids.end(), entry,
                     "the mesh has no surface with this tag (" + std::to_string(id) + ")");
        std::set<unsigned> volumes;
        for (const auto &cell : mesh.active_cell_iterators())
          volumes.insert(cell->material_id());
        for (const auto &[id, m] : p.volume_materials)
          file.check(volumes.count(id) > 0, "Material/Models by volume",
                     "gives a material to volume " + std::to_string(id) + ", which the mesh does not have");
      }
    return p;
  }

  void QuasiStaticSolver::make_reference_mesh(const Parameters &parameters, Triangulation<3> &mesh)
  {
    if (parameters.fusiform)
      make_fusiform_muscle(*parameters.fusiform, mesh);
    else if (parameters.mesh_file.empty())
      {
        GridGenerator::subdivided_hyper_rectangle(mesh, {parameters.cells_x, parameters.cells_y, parameters.cells_z},
                                                Point<3>(0, 0, 0),
                                                Point<3>(parameters.length, parameters.width, parameters.height),
                                                /*colorize=*/true);
        mesh.refine_global(parameters.box_refinements);
      }
    else
      {
        GridIn<3>     grid_in(mesh);
        std::ifstream in(parameters.mesh_file);
        try
          {
            grid_in.read_msh(in);
          }
        catch (const std::exception &e)
          {
            throw InputError(parameters.mesh_file + ": not a readable Gmsh mesh of hexahedra: " +
                             std::string(e.what()).substr(0, 400));
          }
        for (const auto &cell : mesh.active_cell_iterators())
          if (cell->reference_cell() != ReferenceCells::Hexahedron)
            throw InputError(parameters.mesh_file + ": has a cell that is not a hexahedron (" +
                             cell->reference_cell().to_string() + "); myocem needs hexahedra "
                             "(scripts/mesh-from-surface splits tetrahedra into hexahedra)");
        mesh.refine_global(parameters.global_refinements);
      }
  }

  QuasiStaticSolver::QuasiStaticSolver(const Material &m, const Parameters &p, const MPI_Comm c)
    : material(m)
    , parameters(p)
    , comm(c)
    , triangulation(c, Triangulation<3>::none,
                    multigrid_levels() ? parallel::distributed::Triangulation<3>::construct_multigrid_hierarchy
                      : parallel::distributed::Triangulation<3>::default_setting)
    , fe(FE_Q<3>(2), 3, *pressure_element(p.discontinuous_pressure), 1)
    , dof_handler(triangulation)
  {
    setup();
  }

  QuasiStaticSolver::~QuasiStaticSolver() = default;

  const Quadrature<3> &QuasiStaticSolver::get_cell_quadrature() const { return cell_quadrature; }

  unsigned QuasiStaticSolver::n_float_multigrid_levels() const { return multigrid ? multigrid->n_float_levels() : 0; }
  unsigned QuasiStaticSolver::n_mirrored_multigrid_levels() const
  {
    return multigrid ? multigrid->n_float_levels(true) : 0;
  }

  bool QuasiStaticSolver::multigrid_levels() const
  {
    return parameters.linear_solver == LinearSolver::iterative &&
           parameters.displacement_preconditioner == DisplacementPreconditioner::geometric_multigrid;
  }

  void QuasiStaticSolver::setup()
  {
    make_reference_mesh(parameters, triangulation);
    if (parameters.extra_cell_work)
      {
        // The fibers near the cells this rank owns before the repartition
        // (the weights ask for the cells' boxes alone, within its region).
        if (parameters.localize_fibers)
          parameters.localize_fibers(triangulation, 0);
        // p4est balances the sum of integer weights: a cell's own 3D work
        // is 1000, its extra work in the same unit.
        const auto connection = triangulation.signals.weight.connect(
          [this](const Triangulation<3>::cell_iterator &cell, const Triangulation<3>::CellStatus) {
            return 1000u + unsigned(std::lround(1000 * std::max(0.0, parameters.extra_cell_work(cell))));
          });
        triangulation.repartition();
        connection.disconnect();
        parameters.extra_cell_work = nullptr; // and what it holds (the fiber nodes of the muscle)
      }
    // A rank without a cell of the 3D mesh makes the solver's collective
    // calls mismatch and the run hang (seen: 6 cells on 8 ranks), so it is
    // refused here, on every rank alike.
    const unsigned idle_ranks = Utilities::MPI::sum(triangulation.n_locally_owned_active_cells() == 0 ? 1u : 0u, comm);
    if (idle_ranks > 0)
      throw InputError("Geometry: the 3D mesh has " + std::to_string(triangulation.n_global_active_cells()) +
                       " cells, and " + std::to_string(idle_ranks) + " of the " +
                       std::to_string(Utilities::MPI::n_mpi_processes(comm)) +
                       " MPI ranks would own none of them; run on fewer ranks, or give the mesh more cells "
                       "('Cells' of a box, 'Cells along' of a fusiform muscle, a finer mesh file)" +
                       (multigrid_levels() ? std::string("; for geometric multigrid the partition keeps the 8 "
                                                         "children of a cell on one rank")
                                           : std::string()));
    // Extent along x and the ids that the boundary conditions need.
    x_min = std::numeric_limits<double>::max();
    x_max = -x_min;
    for (const auto &v : triangulation.get_vertices())
      {
        x_min = std::min(x_min, v[0]);
        x_max = std::max(x_max, v[0]);
      }
    {
      // Every volume with a material of its own must be in the mesh.
      std::set<unsigned> volumes;
      for (const auto &cell : triangulation.active_cell_iterators())
        if (cell->is_locally_owned())
          volumes.insert(cell->material_id());
      for (const auto &[id, m] : parameters.volume_materials)
        if (Utilities::MPI::max(int(volumes.count(id)), comm) == 0)
          throw InputError((parameters.mesh_file.empty() ? std::string("the mesh") : parameters.mesh_file) +
                           ": has no volume with tag " + std::to_string(id) +
                           " (Material/Models by volume gives it a material)");
    }
    {
      const auto ids = triangulation.get_boundary_ids();
      for (const unsigned id : {parameters.start_face, parameters.end_face})
        if (std::find(ids.begin(), ids.end(), id) == ids.end())
          throw InputError((parameters.mesh_file.empty() ? std::string("the box") : parameters.mesh_file) +
                           ": has no boundary with id " + std::to_string(id) + " (an end face)");
    }

    dof_handler.distribute_dofs(fe);
    const std::vector<unsigned> blocks{0, 0, 0, 1};
    DoFRenumbering::component_wise(dof_handler, blocks);
    n_u      = DoFTools::count_dofs_per_fe_block(dof_handler, blocks)[0];
    owned    = dof_handler.locally_owned_dofs();
    DoFTools::extract_locally_relevant_dofs(dof_handler, relevant);
    owned_u = owned.get_view(0, n_u);
    owned_p = owned.get_view(n_u, dof_handler.n_dofs());

    solution.reinit(owned, comm);
    residual.reinit(owned, comm);
    unconstrained_residual.reinit(owned, comm);
    ghosted.reinit(owned, relevant, comm);

    // All couplings of the cells (no constraints): the pattern stays valid
    // whichever faces are constrained. The direct solver factorizes the
    // whole tangent; the iterative one applies it from its blocks K and
    // B^T (BlockTangent), which its preconditioner needs anyway.
    if (parameters.linear_solver == LinearSolver::direct)
      {
        TrilinosWrappers::SparsityPattern sparsity(owned, owned, relevant, comm);
        DoFTools::make_sparsity_pattern(dof_handler, sparsity, AffineConstraints<double>(), true,
                                        Utilities::MPI::this_mpi_process(comm));
        sparsity.compress();
        tangent.reinit(sparsity);
      }
    direct.reset(); // the analysis of the old pattern
    if (parameters.linear_solver == LinearSolver::iterative)
      {
        // K and B^T (the u rows, the p columns counted from 0), from the
        // same cells.
        const IndexSet relevant_u = relevant.get_view(0, n_u);
        TrilinosWrappers::SparsityPattern sparsity_uu(owned_u, owned_u, relevant_u, comm),
          sparsity_up(owned_u, owned_p, relevant_u, comm);
        std::vector<types::global_dof_index> indices(fe.n_dofs_per_cell()), u_indices, p_indices;
        for (const auto &cell : dof_handler.active_cell_iterators())
          if (cell->is_locally_owned())
            {
              cell->get_dof_indices(indices);
              u_indices.clear();
              p_indices.clear();
              for (unsigned i = 0; i < indices.size(); ++i)
                if (fe.system_to_component_index(i).first < 3)
                  u_indices.push_back(indices[i]);
                else
                  p_indices.push_back(indices[i] - n_u);
              for (const auto row : u_indices)
                {
                  sparsity_uu.add_entries(row, u_indices.begin(), u_indices.end());
                  sparsity_up.add_entries(row, p_indices.begin(), p_indices.end());
                }
            }
        sparsity_uu.compress();
        tangent_uu.reinit(sparsity_uu);
        sparsity_up.compress();
        tangent_up.reinit(sparsity_up);
        if (parameters.schur_approximation == SchurApproximation::pressure_mass)
          assemble_pressure_mass(); // the Schur complement's approximation -M_p / mu
        if (multigrid_levels())
          multigrid = std::make_unique<DisplacementMultigrid>(dof_handler, n_u, owned_u, comm,
                                                              parameters.single_precision_smoothing);
      }

    // Reference x of the owned dofs of u_x (the predictor), the owned u_x
    // dofs of the end face, its area, and the quadrature points.
    // (From the Q2 element's support points: DoFTools' support-point map
    // needs them for every component, and P1 has none.) For the iterative
    // solver, from the same points: the six rigid-body motions at the owned
    // u dofs, AMG's near null space (3 translations and the rotations about
    // the axes through the origin, omega x X).
    {
      const auto           &unit = fe.base_element(0).get_unit_support_points();
      const MappingQ1<3>    mapping;
      std::vector<types::global_dof_index> indices(fe.n_dofs_per_cell());
      std::map<types::global_dof_index, double> x_of;
      const bool with_modes = parameters.linear_solver == LinearSolver::iterative;
      rigid_body_modes.assign(with_modes ? 6 : 0, std::vector<double>(owned_u.n_elements(), 0.0));
      for (const auto &cell : dof_handler.active_cell_iterators())
        if (cell->is_locally_owned())
          {
            cell->get_dof_indices(indices);
            for (unsigned i = 0; i < indices.size(); ++i)
              {
                const unsigned c = fe.system_to_component_index(i).first;
                if (c >= 3 || !owned.is_element(indices[i]))
                  continue;
                const Point<3> X = mapping.transform_unit_to_real_cell(cell, unit[fe.system_to_base_index(i).second]);
                if (c == 0)
                  x_of[indices[i]] = X[0];
                if (!with_modes)
                  continue;
                const auto k           = owned_u.index_within_set(indices[i]);
                rigid_body_modes[c][k] = 1;
                rigid_body_modes[3][k] = c == 1 ? -X[2] : c == 2 ? X[1] : 0.0; // about x: (e_x x X)_c
                rigid_body_modes[4][k] = c == 0 ? X[2] : c == 2 ? -X[0] : 0.0; // about y
                rigid_body_modes[5][k] = c == 0 ? -X[1] : c == 1 ? X[0] : 0.0; // about z
              }
          }
      axial_dofs.assign(x_of.begin(), x_of.end());
    }
    for (const auto i : DoFTools::extract_boundary_dofs(dof_handler, component(0), {types::boundary_id(parameters.end_face)}))
      if (owned.is_element(i))
        end_face_axial_dofs.push_back(i);
    FEValues<3>     fe_values(fe, cell_quadrature, update_quadrature_points);
    FEFaceValues<3> face_values(fe, face_quadrature, update_JxW_values);
    // a0 from fibers that a rank knows only near its own cells: at all its
    // points first, and again with a wider margin while a search went
    // beyond the fibers it knew.
    std::vector<Tensor<1, 3>> localized_a0;
    if (parameters.fiber_directions && !parameters.element_fiber_directions)
      {
        std::vector<Point<3>> points;
        for (const auto &cell : dof_handler.active_cell_iterators())
          if (cell->is_locally_owned())
            {
              fe_values.reinit(cell);
              const auto &x = fe_values.get_quadrature_points();
              points.insert(points.end(), x.begin(), x.end());
            }
        localized_a0 = parameters.fiber_directions(points);
      }
    else if (parameters.fiber_direction && !parameters.element_fiber_directions && parameters.localize_fibers)
      for (unsigned attempt = 0;; ++attempt)
        {
          parameters.localize_fibers(triangulation, attempt);
          localized_a0.clear();
          for (const auto &cell : dof_handler.active_cell_iterators())
            if (cell->is_locally_owned())
              {
                fe_values.reinit(cell);
                for (const auto &x : fe_values.get_quadrature_points())
                  localized_a0.push_back(parameters.fiber_direction(x));
              }
          if (!Utilities::MPI::logical_or(parameters.fibers_beyond && parameters.fibers_beyond(), comm))
            break;
        }
    for (const auto &cell : dof_handler.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          fe_values.reinit(cell);
          // A mesh field gives a0 per hexahedron of the file, i.e. per coarse cell.
          const Tensor<1, 3> *element_a0 = nullptr;
          if (parameters.element_fiber_directions)
            {
              auto coarse = typename Triangulation<3>::cell_iterator(cell);
              while (coarse->level() > 0)
                coarse = coarse->parent();
              element_a0 = &parameters.element_fiber_directions->at(coarse->center(), 1e-6 * coarse->diameter(),
                                                                     parameters.mesh_file);
            }
          for (const auto &x : fe_values.get_quadrature_points())
            {
              q_points.push_back(x);
              Tensor<1, 3> a0({1.0, 0.0, 0.0});
              if (element_a0)
                a0 = *element_a0;
              else if (!localized_a0.empty())
                a0 = localized_a0[q_points.size() - 1];
              else if (parameters.fiber_direction)
                a0 = parameters.fiber_direction(x);
              if (!(a0.norm() > 0))
                {
                  std::ostringstream message;
                  message << "the fiber direction is zero or not finite at X = (" << x << ") cm";
                  throw RunError(message.str());
                }
              q_fiber_direction.push_back(a0 / a0.norm());
              const auto by_volume = parameters.volume_materials.find(cell->material_id());
              const Material &m    = by_volume == parameters.volume_materials.end() ? material : *by_volume->second;
              q_material.push_back(&m);
              q_pressure_shift.push_back(m.reference_pressure() - material.reference_pressure());
            }
          for (const auto f : cell->face_indices())
            if (cell->face(f)->at_boundary() && cell->face(f)->boundary_id() == parameters.end_face)
              {
                face_values.reinit(cell, f);
                for (unsigned q = 0; q < face_quadrature.size(); ++q)
                  end_area += face_values.JxW(q);
              }
        }
    end_area = Utilities::MPI::sum(end_area, comm);
    q_gamma.assign(q_points.size(), 0.0);
    // a0 is kept per quadrature point from here on; a0(X) taken from the
    // fibers holds a copy of every fiber and its search tree, the largest
    // thing a rank of a big muscle would otherwise keep for the whole run.
    parameters.fiber_direction  = nullptr;
    parameters.fiber_directions = nullptr;
    parameters.localize_fibers  = nullptr;
    parameters.fibers_beyond   = nullptr;

    // The stress-free reference state has p = p0, not 0 (for P1: the
    // constant shape function of each cell takes p0, the linear ones 0).
    if (parameters.discontinuous_pressure)
      {
        std::vector<types::global_dof_index> indices(fe.n_dofs_per_cell());
        for (const auto &cell : dof_handler.active_cell_iterators())
          if (cell->is_locally_owned())
            {
              cell->get_dof_indices(indices);
              for (unsigned i = 0; i < indices.size(); ++i)
                if (fe.system_to_component_index(i).first == 3)
                  solution(indices[i]) = fe.system_to_component_index(i).second == 0 ? material.reference_pressure() : 0.0;
            }
      }
    else
      for (const auto i : owned_p)
        solution(n_u + i) = material.reference_pressure();
    solution.compress(VectorOperation::insert);
    make_constraints(0, false);
    update_ghosts();
  }

  void QuasiStaticSolver::make_constraints(const double end_displacement, const bool free_end)
  {
    // The solution takes the prescribed values; the Newton updates are
    // constrained to zero on the same dofs.
    if (free_end != end_free)
      factorized = false; // another set of constrained dofs
    end_free = free_end;
    end_u    = end_displacement;
    std::map<types::global_dof_index, double> values;
    const Functions::ZeroFunction<3>          zero(4);
    const Functions::ConstantFunction<3>      end_value(end_displacement, 4);
    for (const auto &[face, c] : zero_update_faces())
      VectorTools::interpolate_boundary_values(dof_handler, face,
                                               face == parameters.end_face && c == 0 ? end_value : zero, values,
                                               component(c));
    constraints.clear();
    constraints.reinit(relevant);
    for (const auto &[dof, value] : values)
      {
        constraints.add_line(dof);
        if (owned.is_element(dof))
          solution(dof) = value;
      }
    constraints.close();
    solution.compress(VectorOperation::insert);
  }

  std::vector<std::pair<types::boundary_id, unsigned>> QuasiStaticSolver::zero_update_faces() const
  {
    std::vector<std::pair<types::boundary_id, unsigned>> faces{{parameters.start_face, 0}};
    if (!end_free)
      faces.emplace_back(parameters.end_face, 0); // the prescribed end displacement
    if (parameters.clamped_ends)
      for (const unsigned face : {parameters.start_face, parameters.end_face})
        for (const unsigned c : {1u, 2u})
          faces.emplace_back(face, c);
    else
      {
        faces.emplace_back(parameters.symmetry_face_y, 1);
        faces.emplace_back(parameters.symmetry_face_z, 2);
      }
    return faces;
  }

  void QuasiStaticSolver::update_ghosts()
  {
    ghosted = solution;
  }

  double QuasiStaticSolver::face_reaction(const unsigned boundary_id) const
  {
    double sum = 0;
    for (const auto i : DoFTools::extract_boundary_dofs(dof_handler, component(0), {types::boundary_id(boundary_id)}))
      if (owned.is_element(i))
        sum += unconstrained_residual(i);
    // The dead load is part of the residual: add it back to get the force
    // that the body exerts (zero when the end face is loaded, as it should be
    // apart from the load itself).
    return Utilities::MPI::sum(sum, comm) + (end_free && boundary_id == parameters.end_face ? traction * end_area : 0.0);
  }

  double QuasiStaticSolver::reaction_force() const
  {
    return face_reaction(parameters.end_face);
  }

  double QuasiStaticSolver::reaction_force_at_start() const
  {
    return face_reaction(parameters.start_face);
  }

  double QuasiStaticSolver::end_displacement() const
  {
    FEFaceValues<3>     face_values(fe, face_quadrature, update_values | update_JxW_values);
    std::vector<double> u(face_quadrature.size());
    const FEValuesExtractors::Scalar axial(0);
    double                           integral = 0;
    for (const auto &cell : dof_handler.active_cell_iterators())
      if (cell->is_locally_owned())
        for (const auto f : cell->face_indices())
          if (cell->face(f)->at_boundary() && cell->face(f)->boundary_id() == parameters.end_face)
            {
              face_values.reinit(cell, f);
              face_values[axial].get_function_values(ghosted, u);
              for (unsigned q = 0; q < u.size(); ++q)
                integral += u[q] * face_values.JxW(q);
            }
    return Utilities::MPI::sum(integral, comm) / end_area;
  }

  void QuasiStaticSolver::restore_state(const State &state)
  {
    solution = state.solution;
    traction = state.traction;
    make_constraints(state.end_u, state.end_free);
    update_ghosts();
    factorized = false;
  }

  void QuasiStaticSolver::set_active_stress(const double gamma)
  {
    q_gamma.assign(q_points.size(), gamma);
    q_gamma_slope.clear();
  }

  void QuasiStaticSolver::set_active_stress(const std::function<double(const Point<3> &)> &gamma)
  {
    for (std::size_t k = 0; k < q_points.size(); ++k)
      q_gamma[k] = gamma(q_points[k]);
    q_gamma_slope.clear();
  }

  void QuasiStaticSolver::set_active_stress_at_points(const std::vector<double> &gamma)
  {
    AssertDimension(gamma.size(), q_points.size());
    q_gamma = gamma;
    q_gamma_slope.clear();
  }

  void QuasiStaticSolver::set_active_stress_at_points(const std::vector<double> &gamma,
                                                      const std::vector<double> &slope,
                                                      const std::vector<double> &lambda_ref,
                                                      const bool                 non_negative)
  {
    AssertDimension(gamma.size(), q_points.size());
    AssertDimension(slope.size(), q_points.size());
    AssertDimension(lambda_ref.size(), q_points.size());
    q_gamma       = gamma;
    q_gamma_slope = slope;
    q_lambda_ref  = lambda_ref;
    q_gamma_non_negative = non_negative;
  }

  std::vector<double> QuasiStaticSolver::fiber_stretch_at_points() const
  {
    FEValues<3>               fe_values(fe, cell_quadrature, update_gradients);
    std::vector<Tensor<2, 3>> grad_u(cell_quadrature.size());
    std::vector<double>       lambda;
    std::size_t               point = 0;
    for (const auto &cell : dof_handler.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          fe_values.reinit(cell);
          fe_values[displacement].get_function_gradients(ghosted, grad_u);
          for (const auto &g : grad_u)
            lambda.push_back(((unit_symmetric_tensor<3>() + g) * q_fiber_direction[point++]).norm());
        }
    return lambda;
  }

  double QuasiStaticSolver::max_volume_change() const
  {
    FEValues<3>               fe_values(fe, cell_quadrature, update_gradients);
    std::vector<Tensor<2, 3>> grad_u(cell_quadrature.size());
    double                    worst = 0;
    for (const auto &cell : dof_handler.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          fe_values.reinit(cell);
          fe_values[displacement].get_function_gradients(ghosted, grad_u);
          for (const auto &g : grad_u)
            worst = std::max(worst, std::fabs(determinant(unit_symmetric_tensor<3>() + g) - 1.0));
        }
    return Utilities::MPI::max(worst, comm);
  }
} // namespace myocem::mechanics

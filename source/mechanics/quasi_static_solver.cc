#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/mechanics/gmsh_element_data.h>
#include <myocem/mechanics/quasi_static_solver.h>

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
#include <map>
#include <ostream>
#include <sstream>

namespace myocem::mechanics
{
  using namespace dealii;

  namespace
  {
    const FEValuesExtractors::Vector displacement(0);
    const FEValuesExtractors::Scalar pressure(3);
    const QGauss<3>                  cell_quadrature(3);
    const QGauss<2>                  face_quadrature(3);

    ComponentMask component(const unsigned c)
    {
      std::vector<bool> mask(4, false);
      mask[c] = true;
      return ComponentMask(mask);
    }

    /// The scalar value of a (possibly differentiated) number.
    double value_of(const ADNumber &x) { return Differentiation::AD::ADNumberTraits<ADNumber>::get_scalar_value(x); }

    /// Q1 (Taylor-Hood) or discontinuous P1 (Q2-P1, per-cell incompressibility).
    std::unique_ptr<FiniteElement<3>> pressure_element(const bool discontinuous)
    {
      if (discontinuous)
        return std::make_unique<FE_DGP<3>>(1);
      return std::make_unique<FE_Q<3>>(1);
    }

    std::unique_ptr<TimerOutput::Scope> scope(TimerOutput *timer, const char *section)
    {
      return timer ? std::make_unique<TimerOutput::Scope>(*timer, section) : nullptr;
    }
  } // namespace

  /**
   * Block-diagonal preconditioner of the saddle-point tangent
   * [[K, B^T], [B, 0]]: one AMG V-cycle on the displacement block K (with the
   * translations as its near null space) and the inverse of the lumped
   * pressure mass matrix times μ for the Schur complement.
   */
  class BlockPreconditioner
  {
  public:
    BlockPreconditioner(const TrilinosWrappers::SparseMatrix &K, const std::vector<std::vector<bool>> &modes,
                        const IndexSet &owned_u, const IndexSet &owned_p, types::global_dof_index n_u,
                        const std::vector<double> &scaled_mass, MPI_Comm comm)
      : owned_u(owned_u)
      , owned_p(owned_p)
      , n_u(n_u)
      , scaled_mass(scaled_mass)
      , src_u(owned_u, comm)
      , dst_u(owned_u, comm)
    {
      TrilinosWrappers::PreconditionAMG::AdditionalData data;
      data.elliptic              = true;
      data.higher_order_elements = true;
      data.smoother_sweeps       = 2;
      data.aggregation_threshold = 0.02;
      data.constant_modes        = modes;
      amg.initialize(K, data);
    }

    void vmult(TrilinosWrappers::MPI::Vector &dst, const TrilinosWrappers::MPI::Vector &src) const
    {
      for (const auto i : owned_u)
        src_u(i) = src(i);
      src_u.compress(VectorOperation::insert);
      amg.vmult(dst_u, src_u);
      for (const auto i : owned_u)
        dst(i) = dst_u(i);
      std::size_t k = 0;
      for (const auto i : owned_p)
        {
          dst(n_u + i) = src(n_u + i) / scaled_mass[k];
          ++k;
        }
      dst.compress(VectorOperation::insert);
    }

  private:
    const IndexSet                        &owned_u, &owned_p;
    const types::global_dof_index          n_u;
    const std::vector<double>             &scaled_mass;
    TrilinosWrappers::PreconditionAMG      amg;
    mutable TrilinosWrappers::MPI::Vector  src_u, dst_u;
  };

  void QuasiStaticSolver::declare_parameters(ParameterHandler &prm)
  {
    prm.enter_subsection("Geometry");
    prm.declare_entry("Length", "4", Patterns::Double(0), "Of the box along the fibers (x), cm.");
    prm.declare_entry("Width", "2", Patterns::Double(0), "Of the box in y, cm.");
    prm.declare_entry("Height", "2", Patterns::Double(0), "Of the box in z, cm.");
    prm.declare_entry("Cells", "4, 2, 2", Patterns::List(Patterns::Integer(1), 3, 3),
                      "Hexahedra of the box along x, y, z (Taylor-Hood Q2-Q1 elements).");
    prm.declare_entry("Boundary conditions", "sliding ends", Patterns::Selection("sliding ends|clamped ends"),
                      "sliding ends: the paper's (end faces constrain the displacement along the fibers "
                      "only, symmetry on the two symmetry faces; a homogeneous stretch is exact); clamped "
                      "ends: both end faces fully fixed (non-homogeneous).");
    prm.declare_entry("Mesh file", "", Patterns::FileName(),
                      "A Gmsh .msh file (coordinates in cm, hexahedra) relative to the .prm file; empty: the "
                      "box of Length x Width x Height with Cells. Its physical surface tags are the boundary "
                      "ids below.");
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
    prm.declare_entry("Newton tolerance", "1e-10", Patterns::Double(0),
                      "Newton stops when |R| falls below this times max(1, |R| at the start of the load step).");
    prm.declare_entry("Maximum Newton iterations", "30", Patterns::Integer(1), "Per load step.");
    prm.declare_entry("Linear solver", "direct", Patterns::Selection("direct|iterative"),
                      "direct: sparse LU (Amesos), best up to some 10^5 dofs; iterative: GMRES with AMG on the "
                      "displacement block and the pressure mass matrix scaled by 1/mu.");
    prm.declare_entry("Direct solver package", "Amesos_Mumps", Patterns::Selection("Amesos_Mumps|Amesos_Klu"),
                      "Amesos_Mumps: distributed multifrontal LU (3x faster than KLU here on one rank); "
                      "Amesos_Klu: serial LU on rank 0.");
    prm.declare_entry("Linear tolerance", "1e-8", Patterns::Double(0), "GMRES residual reduction.");
    prm.declare_entry("Pressure element", "Q1", Patterns::Selection("Q1|P1 discontinuous"),
                      "Q1: Taylor-Hood Q2-Q1 (the original work); P1 discontinuous: Q2-P1, incompressible "
                      "in the mean of every cell.");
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
    p.clamped_ends   = prm.get("Boundary conditions") == "clamped ends";
    if (!prm.get("Mesh file").empty())
      {
        p.mesh_file = file.resolve_path(prm.get("Mesh file"));
        file.require_readable("Geometry/Mesh file", p.mesh_file);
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
    p.max_newton_iterations = prm.get_integer("Maximum Newton iterations");
    p.linear_solver         = prm.get("Linear solver") == "direct" ? LinearSolver::direct : LinearSolver::iterative;
    p.direct_solver         = prm.get("Direct solver package");
    p.linear_tolerance      = prm.get_double("Linear tolerance");
    p.reuse_factorization   = prm.get_bool("Reuse factorization");
    p.discontinuous_pressure = prm.get("Pressure element") == "P1 discontinuous";
    prm.leave_subsection();
    file.check(p.newton_tolerance > 0, "Mechanics/Newton tolerance", "must be > 0");
    file.check(p.start_face != p.end_face, "Geometry/End face id", "must differ from the start face id");
    return p;
  }

  QuasiStaticSolver::QuasiStaticSolver(const Material &m, const Parameters &p, const MPI_Comm c)
    : material(m)
    , parameters(p)
    , comm(c)
    , triangulation(c)
    , fe(FE_Q<3>(2), 3, *pressure_element(p.discontinuous_pressure), 1)
    , dof_handler(triangulation)
  {
    setup();
  }

  QuasiStaticSolver::~QuasiStaticSolver() = default;

  void QuasiStaticSolver::setup()
  {
    if (parameters.mesh_file.empty())
      GridGenerator::subdivided_hyper_rectangle(triangulation,
                                                {parameters.cells_x, parameters.cells_y, parameters.cells_z},
                                                Point<3>(0, 0, 0),
                                                Point<3>(parameters.length, parameters.width, parameters.height),
                                                /*colorize=*/true);
    else
      {
        GridIn<3>     grid_in(triangulation);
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
        triangulation.refine_global(parameters.global_refinements);
      }
    // Extent along x and the ids that the boundary conditions need.
    x_min = std::numeric_limits<double>::max();
    x_max = -x_min;
    for (const auto &v : triangulation.get_vertices())
      {
        x_min = std::min(x_min, v[0]);
        x_max = std::max(x_max, v[0]);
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
    // whichever faces are constrained.
    TrilinosWrappers::SparsityPattern sparsity(owned, owned, relevant, comm);
    DoFTools::make_sparsity_pattern(dof_handler, sparsity, AffineConstraints<double>(), true,
                                    Utilities::MPI::this_mpi_process(comm));
    sparsity.compress();
    tangent.reinit(sparsity);
    if (parameters.linear_solver == LinearSolver::iterative)
      {
        const IndexSet relevant_u = relevant.get_view(0, n_u);
        TrilinosWrappers::SparsityPattern sparsity_uu(owned_u, owned_u, relevant_u, comm);
        std::vector<types::global_dof_index> indices(fe.n_dofs_per_cell()), u_indices;
        for (const auto &cell : dof_handler.active_cell_iterators())
          if (cell->is_locally_owned())
            {
              cell->get_dof_indices(indices);
              u_indices.clear();
              for (unsigned i = 0; i < indices.size(); ++i)
                if (fe.system_to_component_index(i).first < 3)
                  u_indices.push_back(indices[i]);
              for (const auto row : u_indices)
                sparsity_uu.add_entries(row, u_indices.begin(), u_indices.end());
            }
        sparsity_uu.compress();
        tangent_uu.reinit(sparsity_uu);
        assemble_pressure_mass();
      }

    // Reference x of the owned dofs of u_x (the predictor), the owned u_x
    // dofs of the end face, its area, and the quadrature points.
    // (From the Q2 element's support points: DoFTools' support-point map
    // needs them for every component, and P1 has none.)
    {
      const auto           &unit = fe.base_element(0).get_unit_support_points();
      const MappingQ1<3>    mapping;
      std::vector<types::global_dof_index> indices(fe.n_dofs_per_cell());
      std::map<types::global_dof_index, double> x_of;
      for (const auto &cell : dof_handler.active_cell_iterators())
        if (cell->is_locally_owned())
          {
            cell->get_dof_indices(indices);
            for (unsigned i = 0; i < indices.size(); ++i)
              if (fe.system_to_component_index(i).first == 0 && owned.is_element(indices[i]))
                x_of[indices[i]] =
                  mapping.transform_unit_to_real_cell(cell, unit[fe.system_to_base_index(i).second])[0];
          }
      axial_dofs.assign(x_of.begin(), x_of.end());
    }
    for (const auto i : DoFTools::extract_boundary_dofs(dof_handler, component(0), {types::boundary_id(parameters.end_face)}))
      if (owned.is_element(i))
        end_face_axial_dofs.push_back(i);
    FEValues<3>     fe_values(fe, cell_quadrature, update_quadrature_points);
    FEFaceValues<3> face_values(fe, face_quadrature, update_JxW_values);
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
              else if (parameters.fiber_direction)
                a0 = parameters.fiber_direction(x);
              if (!(a0.norm() > 0))
                {
                  std::ostringstream message;
                  message << "the fiber direction is zero or not finite at X = (" << x << ") cm";
                  throw RunError(message.str());
                }
              q_fiber_direction.push_back(a0 / a0.norm());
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

  void QuasiStaticSolver::assemble_pressure_mass()
  {
    // Row sums of the Q1 pressure mass matrix (the diagonal of the P1 one,
    // whose Legendre basis is orthogonal) over 1/μ: the Schur complement
    // approximation of the block preconditioner.
    TrilinosWrappers::MPI::Vector        lumped(owned, comm);
    FEValues<3>                          fe_values(fe, cell_quadrature, update_values | update_JxW_values);
    std::vector<types::global_dof_index> indices(fe.n_dofs_per_cell());
    Vector<double>                       cell_mass(fe.n_dofs_per_cell());
    for (const auto &cell : dof_handler.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          fe_values.reinit(cell);
          cell->get_dof_indices(indices);
          cell_mass = 0;
          for (unsigned i = 0; i < indices.size(); ++i)
            if (fe.system_to_component_index(i).first == 3)
              for (unsigned q = 0; q < cell_quadrature.size(); ++q)
                cell_mass[i] += fe_values.shape_value_component(i, q, 3) *
                                (parameters.discontinuous_pressure ? fe_values.shape_value_component(i, q, 3) : 1.0) *
                                fe_values.JxW(q);
          lumped.add(indices, cell_mass);
        }
    lumped.compress(VectorOperation::add);
    lumped_pressure_mass.clear();
    for (const auto i : owned_p)
      lumped_pressure_mass.push_back(lumped(n_u + i) / material.shear_modulus());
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
    VectorTools::interpolate_boundary_values(dof_handler, parameters.start_face, zero, values, component(0));
    if (!free_end)
      VectorTools::interpolate_boundary_values(dof_handler, parameters.end_face,
                                               Functions::ConstantFunction<3>(end_displacement, 4), values,
                                               component(0));
    if (parameters.clamped_ends)
      for (const unsigned face : {parameters.start_face, parameters.end_face})
        for (const unsigned c : {1u, 2u})
          VectorTools::interpolate_boundary_values(dof_handler, face, zero, values, component(c));
    else
      {
        VectorTools::interpolate_boundary_values(dof_handler, parameters.symmetry_face_y, zero, values, component(1));
        VectorTools::interpolate_boundary_values(dof_handler, parameters.symmetry_face_z, zero, values, component(2));
      }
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

  void QuasiStaticSolver::update_ghosts()
  {
    ghosted = solution;
  }

  void QuasiStaticSolver::assemble(const bool with_matrix)
  {
    const auto  timing = scope(timer, with_matrix ? "assemble tangent" : "assemble residual");
    FEValues<3> fe_values(fe, cell_quadrature, update_values | update_gradients | update_JxW_values);
    FEFaceValues<3>    face_values(fe, face_quadrature, update_values | update_JxW_values);
    const unsigned     n_dofs = fe.n_dofs_per_cell(), n_q = cell_quadrature.size();
    const bool         with_uu = with_matrix && parameters.linear_solver == LinearSolver::iterative;
    FullMatrix<double> cell_matrix(n_dofs, n_dofs), cell_uu;
    Vector<double>     cell_residual(n_dofs);
    std::vector<types::global_dof_index> dof_indices(n_dofs), u_indices;
    std::vector<unsigned>                u_local;
    if (with_matrix)
      tangent = 0;
    if (with_uu)
      tangent_uu = 0;
    residual               = 0;
    unconstrained_residual = 0;
    // Shape data by dof: its component, and the gradient (u) or value (p).
    std::vector<unsigned>     comp(n_dofs);
    std::vector<Tensor<1, 3>> grad(n_dofs);
    std::vector<double>       value(n_dofs);
    std::vector<Tensor<2, 3>> grad_u(n_q), B(n_dofs);
    std::vector<double>       p(n_q);
    for (unsigned i = 0; i < n_dofs; ++i)
      {
        comp[i] = fe.system_to_component_index(i).first;
        if (comp[i] < 3)
          u_local.push_back(i);
      }
    if (with_uu)
      cell_uu.reinit(u_local.size(), u_local.size());
    std::size_t point = 0; // index into the quadrature-point data
    for (const auto &cell : dof_handler.active_cell_iterators())
      {
        if (!cell->is_locally_owned())
          continue;
        fe_values.reinit(cell);
        cell->get_dof_indices(dof_indices);
        fe_values[displacement].get_function_gradients(ghosted, grad_u);
        fe_values[pressure].get_function_values(ghosted, p);
        cell_residual = 0;
        cell_matrix   = 0;
        for (unsigned q = 0; q < n_q; ++q, ++point)
          {
            // P(F) = F (S(C) - p J C^-1) at the point, with dP/dF by automatic
            // differentiation over the nine components of F; the tangent is
            // contracted with the shape gradients below instead of being
            // differentiated through all dofs of the cell.
            Tensor<2, 3, ADNumber> F;
            for (unsigned a = 0; a < 3; ++a)
              for (unsigned b = 0; b < 3; ++b)
                {
                  const double v = (a == b ? 1.0 : 0.0) + grad_u[q][a][b];
                  F[a][b]        = with_matrix ? ADNumber(9, 3 * a + b, v) : ADNumber(v);
                }
            const Tensor<2, 3, ADNumber> C    = transpose(F) * F;
            const ADNumber               J    = determinant(F);
            const ADNumber               pJ   = p[q] * J;
            const ADNumber               gamma = active_stress(C, point);
            const Tensor<2, 3, ADNumber> S     = material.stress(C, q_fiber_direction[point], gamma) -
                                             pJ * invert(C);
            const Tensor<2, 3, ADNumber> P_ad = F * S;
            Tensor<2, 3>                 P, F_value;
            Tensor<4, 3>                 A; // dP_ab / dF_cd
            for (unsigned a = 0; a < 3; ++a)
              for (unsigned b = 0; b < 3; ++b)
                {
                  P[a][b]       = P_ad[a][b].val();
                  F_value[a][b] = F[a][b].val();
                  if (with_matrix)
                    for (unsigned c = 0; c < 3; ++c)
                      for (unsigned d = 0; d < 3; ++d)
                        A[a][b][c][d] = P_ad[a][b].dx(3 * c + d);
                }
            const double       j      = J.val();
            const Tensor<2, 3> JFinvT = j * transpose(invert(F_value)); // dJ/dF
            const double       dx     = fe_values.JxW(q);
            for (unsigned i = 0; i < n_dofs; ++i)
              if (comp[i] < 3)
                grad[i] = fe_values.shape_grad_component(i, q, comp[i]);
              else
                value[i] = fe_values.shape_value_component(i, q, 3);
            for (unsigned i = 0; i < n_dofs; ++i)
              cell_residual[i] += (comp[i] < 3 ? grad[i] * P[comp[i]] : -(j - 1.0) * value[i]) * dx;
            if (!with_matrix)
              continue;
            // B_j = A : grad(phi_j), for each displacement dof j.
            for (unsigned jd = 0; jd < n_dofs; ++jd)
              if (comp[jd] < 3)
                for (unsigned a = 0; a < 3; ++a)
                  for (unsigned b = 0; b < 3; ++b)
                    {
                      double sum = 0;
                      for (unsigned d = 0; d < 3; ++d)
                        sum += A[a][b][comp[jd]][d] * grad[jd][d];
                      B[jd][a][b] = sum;
                    }
            for (unsigned i = 0; i < n_dofs; ++i)
              for (unsigned jd = 0; jd < n_dofs; ++jd)
                {
                  double k = 0;
                  if (comp[i] < 3 && comp[jd] < 3)
                    k = grad[i] * B[jd][comp[i]];
                  else if (comp[i] < 3) // d R_u / d p = -J F^-T : grad(phi)
                    k = -(grad[i] * JFinvT[comp[i]]) * value[jd];
                  else if (comp[jd] < 3) // d R_p / d u = -(J F^-T : grad(phi)) phi_p
                    k = -(grad[jd] * JFinvT[comp[jd]]) * value[i];
                  cell_matrix(i, jd) += k * dx;
                }
          }
        // A dead load on a released end face: - ∫ t0 δu_x dA.
        if (end_free && traction != 0)
          for (const auto f : cell->face_indices())
            if (cell->face(f)->at_boundary() && cell->face(f)->boundary_id() == parameters.end_face)
              {
                face_values.reinit(cell, f);
                for (unsigned q = 0; q < face_quadrature.size(); ++q)
                  for (unsigned i = 0; i < n_dofs; ++i)
                    if (comp[i] == 0)
                      cell_residual[i] -= traction * face_values.shape_value_component(i, q, 0) * face_values.JxW(q);
              }
        unconstrained_residual.add(dof_indices, cell_residual);
        if (with_matrix)
          constraints.distribute_local_to_global(cell_matrix, cell_residual, dof_indices, tangent, residual);
        else
          constraints.distribute_local_to_global(cell_residual, dof_indices, residual);
        if (with_uu)
          {
            u_indices.clear();
            for (unsigned a = 0; a < u_local.size(); ++a)
              {
                u_indices.push_back(dof_indices[u_local[a]]);
                for (unsigned b = 0; b < u_local.size(); ++b)
                  cell_uu(a, b) = cell_matrix(u_local[a], u_local[b]);
              }
            constraints.distribute_local_to_global(cell_uu, u_indices, tangent_uu);
          }
      }
    if (with_matrix)
      tangent.compress(VectorOperation::add);
    if (with_uu)
      tangent_uu.compress(VectorOperation::add);
    residual.compress(VectorOperation::add);
    unconstrained_residual.compress(VectorOperation::add);
  }

  void QuasiStaticSolver::factorize()
  {
    const auto timing = scope(timer, "factorize");
    if (parameters.linear_solver == LinearSolver::direct)
      {
        direct_control = std::make_unique<SolverControl>(1, 0);
        direct         = std::make_unique<TrilinosWrappers::SolverDirect>(
          *direct_control, TrilinosWrappers::SolverDirect::AdditionalData(false, parameters.direct_solver));
        direct->initialize(tangent);
      }
    else
      {
        std::vector<std::vector<bool>> modes;
        std::vector<bool>              mask{true, true, true, false};
        DoFTools::extract_constant_modes(dof_handler, ComponentMask(mask), modes);
        for (auto &mode : modes) // the owned u dofs come first among the owned dofs
          mode.resize(owned_u.n_elements());
        preconditioner = std::make_unique<BlockPreconditioner>(tangent_uu, modes, owned_u, owned_p, n_u,
                                                               lumped_pressure_mass, comm);
      }
    factorized = true;
    ++factorizations;
  }

  void QuasiStaticSolver::solve_linear(TrilinosWrappers::MPI::Vector &x, const TrilinosWrappers::MPI::Vector &b)
  {
    const auto timing = scope(timer, "solve");
    if (parameters.linear_solver == LinearSolver::direct)
      {
        direct->solve(x, b);
        return;
      }
    SolverControl control(2000, parameters.linear_tolerance * b.l2_norm());
    SolverGMRES<TrilinosWrappers::MPI::Vector> gmres(
      control, SolverGMRES<TrilinosWrappers::MPI::Vector>::AdditionalData(200, true));
    x = 0;
    try
      {
        gmres.solve(tangent, x, b, *preconditioner);
      }
    catch (const SolverControl::NoConvergence &e)
      {
        // An inexact step: the line search and the Newton test judge it.
      }
    linear_iterations += control.last_step();
  }

  unsigned QuasiStaticSolver::solve_stretch(const double lambda, std::ostream *log)
  {
    return solve_end_displacement((lambda - 1.0) * specimen_length(), log);
  }

  unsigned QuasiStaticSolver::solve_stretch_with_retry(const double lambda, const unsigned max_halvings,
                                                       std::ostream *log, unsigned *halvings)
  {
    const double from  = 1.0 + (end_free ? end_displacement() : end_u) / specimen_length();
    const State  start = save_state();
    try
      {
        return solve_stretch(lambda, log);
      }
    catch (const NumericalFailure &e)
      {
        restore_state(start);
        if (max_halvings == 0)
          throw;
        if (halvings)
          ++*halvings;
        if (log)
          *log << "  the load step from lambda = " << from << " to " << lambda << " failed (" << e.what()
               << "): two steps of half the increment" << std::endl;
        const double middle = 0.5 * (from + lambda);
        const unsigned first = solve_stretch_with_retry(middle, max_halvings - 1, log, halvings);
        return first + solve_stretch_with_retry(lambda, max_halvings - 1, log, halvings);
      }
  }

  unsigned QuasiStaticSolver::solve_end_displacement(const double u_end, std::ostream *log)
  {
    // Predictor: the change of the end displacement spread linearly along
    // x, as in a homogeneous stretch; Newton corrects the rest.
    const double change = u_end - (end_free ? end_displacement() : end_u);
    for (const auto &[i, x] : axial_dofs)
      solution(i) += change * (x - x_min) / specimen_length();
    solution.compress(VectorOperation::insert);
    make_constraints(u_end, false);
    std::ostringstream what;
    what << "u_end = " << u_end << " cm";
    return newton(what.str(), log);
  }

  unsigned QuasiStaticSolver::solve_end_force(const double force, std::ostream *log)
  {
    traction = force / end_area;
    make_constraints(0, true);
    std::ostringstream what;
    what << "end force = " << force << " kPa cm^2";
    return newton(what.str(), log);
  }

  unsigned QuasiStaticSolver::newton(const std::string &what, std::ostream *log)
  {
    // Modified Newton first; if it fails, full Newton from the same start.
    const TrilinosWrappers::MPI::Vector start(solution);
    try
      {
        return newton_iterations(what, log, parameters.reuse_factorization);
      }
    catch (const NumericalFailure &)
      {
        if (!parameters.reuse_factorization)
          throw;
        if (log)
          *log << "\n    modified Newton failed; full Newton from the start of the load step" << std::endl;
        solution = start;
        return newton_iterations(what, log, false);
      }
  }

  unsigned QuasiStaticSolver::newton_iterations(const std::string &what, std::ostream *log, const bool reuse)
  {
    update_ghosts();
    assemble(false);
    const double r0 = residual_norm();
    double       r  = r0;
    if (log)
      *log << "    " << what << ": |R| = " << r;
    // A kept factorization (modified Newton) costs a solve per iteration;
    // it is renewed when it no longer reduces the residual tenfold.
    double                        reduction = 0;
    TrilinosWrappers::MPI::Vector update(owned, comm), rhs(owned, comm), start(owned, comm);
    for (unsigned it = 0; it < parameters.max_newton_iterations; ++it)
      {
        if (r <= parameters.newton_tolerance * std::max(r0, 1.0))
          {
            if (log)
              *log << "  (" << it << " Newton iterations)" << std::endl;
            return it;
          }
        if (!factorized || !reuse || reduction > parameters.refactorization_threshold)
          {
            assemble(true);
            factorize();
          }
        rhs = residual;
        rhs *= -1.0;
        solve_linear(update, rhs);
        constraints.set_zero(update);
        if (log && parameters.linear_solver == LinearSolver::iterative)
          *log << " [" << linear_iterations << "]";
        // Backtracking on |R|: full Newton steps near the solution.
        start        = solution;
        double step  = 1.0, trial = 0;
        for (unsigned k = 0; k < 10; ++k, step *= 0.5)
          {
            solution = start;
            solution.add(step, update);
            update_ghosts();
            assemble(false);
            trial = residual_norm();
            if (std::isfinite(trial) && trial < (1 - 1e-4 * step) * r)
              break;
          }
        reduction = trial / r;
        r         = trial;
        if (log)
          *log << " " << r;
        if (!std::isfinite(r))
          break;
      }
    // Converged in the last iteration allowed.
    if (r <= parameters.newton_tolerance * std::max(r0, 1.0))
      {
        if (log)
          *log << "  (" << parameters.max_newton_iterations << " Newton iterations)" << std::endl;
        return parameters.max_newton_iterations;
      }
    std::ostringstream message;
    message << "Newton did not converge at " << what << " (|R| = " << r << " after "
            << parameters.max_newton_iterations << " iterations)";
    factorized = false;
    throw NumericalFailure(message.str());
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

  ADNumber QuasiStaticSolver::active_stress(const Tensor<2, 3, ADNumber> &C, const std::size_t point) const
  {
    if (q_gamma_slope.empty())
      return ADNumber(q_gamma[point]);
    const auto &a0 = q_fiber_direction[point];
    ADNumber    I4 = 0;
    for (unsigned i = 0; i < 3; ++i)
      for (unsigned j = 0; j < 3; ++j)
        I4 += a0[i] * C[i][j] * a0[j];
    const ADNumber lambda = std::sqrt(I4);
    return q_gamma[point] + q_gamma_slope[point] * (lambda - q_lambda_ref[point]);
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
                                                      const std::vector<double> &lambda_ref)
  {
    AssertDimension(gamma.size(), q_points.size());
    AssertDimension(slope.size(), q_points.size());
    AssertDimension(lambda_ref.size(), q_points.size());
    q_gamma       = gamma;
    q_gamma_slope = slope;
    q_lambda_ref  = lambda_ref;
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

  io::PolylineData QuasiStaticSolver::body_output() const
  {
    // Each cell as 2 x 2 x 2 hexahedra through its Q2 nodes, at their
    // reference positions (ParaView: Warp By Vector on u), with u and p at
    // the points and per cell the averages over its quadrature points of J,
    // the fiber stretch, gamma and the Cauchy stress. Written by hand, not
    // by DataOut: DataOut's ghosted copy of the solution (a new partitioner)
    // hangs with deal.II 9.4 and OpenMPI on two ranks from some 10^4 dofs on.
    std::vector<Point<3>> nodes;
    for (unsigned k = 0; k <= 2; ++k)
      for (unsigned j = 0; j <= 2; ++j)
        for (unsigned i = 0; i <= 2; ++i)
          nodes.emplace_back(0.5 * i, 0.5 * j, 0.5 * k);
    const Quadrature<3>       node_quadrature(nodes);
    FEValues<3>               at_nodes(fe, node_quadrature, update_values | update_quadrature_points);
    FEValues<3>               fe_values(fe, cell_quadrature, update_gradients | update_values);
    const unsigned            n_q = cell_quadrature.size();
    std::vector<Tensor<2, 3>> grad_u(n_q);
    std::vector<double>       p(n_q), p_nodes(nodes.size());
    std::vector<Tensor<1, 3>> u_nodes(nodes.size());
    const unsigned            pairs[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
    const char *const         labels[6]   = {"cauchy_xx_kPa", "cauchy_yy_kPa", "cauchy_zz_kPa",
                                             "cauchy_xy_kPa", "cauchy_xz_kPa", "cauchy_yz_kPa"};
    io::PolylineData          data;
    data.vtk_cell_type = 12; // VTK_HEXAHEDRON
    std::vector<double> u_values, p_values, J, stretch, gamma, rank;
    std::vector<std::vector<double>> cauchy(6);
    std::size_t                      point = 0;
    const double                     subdomain = Utilities::MPI::this_mpi_process(comm);
    for (const auto &cell : dof_handler.active_cell_iterators())
      {
        if (!cell->is_locally_owned())
          continue;
        at_nodes.reinit(cell);
        at_nodes[displacement].get_function_values(ghosted, u_nodes);
        at_nodes[pressure].get_function_values(ghosted, p_nodes);
        fe_values.reinit(cell);
        fe_values[displacement].get_function_gradients(ghosted, grad_u);
        fe_values[pressure].get_function_values(ghosted, p);
        double cell_J = 0, cell_stretch = 0, cell_gamma = 0, cell_sigma[6] = {0, 0, 0, 0, 0, 0};
        for (unsigned q = 0; q < n_q; ++q, ++point)
          {
            const Tensor<2, 3>     F = unit_symmetric_tensor<3>() + grad_u[q];
            const double           j = determinant(F);
            const Tensor<2, 3>     C = transpose(F) * F;
            Tensor<2, 3, ADNumber> C_ad;
            for (unsigned a = 0; a < 3; ++a)
              for (unsigned b = 0; b < 3; ++b)
                C_ad[a][b] = C[a][b];
            const ADNumber gamma_ad = active_stress(C_ad, point);
            const auto     S_ad     = material.stress(C_ad, q_fiber_direction[point], gamma_ad);
            Tensor<2, 3>   S;
            for (unsigned a = 0; a < 3; ++a)
              for (unsigned b = 0; b < 3; ++b)
                S[a][b] = value_of(S_ad[a][b]);
            S -= p[q] * j * invert(C);
            const Tensor<2, 3> sigma = F * S * transpose(F) / j;
            const auto        &a0    = q_fiber_direction[point];
            cell_J += j / n_q;
            cell_stretch += std::sqrt(a0 * (C * a0)) / n_q;
            cell_gamma += value_of(gamma_ad) / n_q;
            for (unsigned k = 0; k < 6; ++k)
              cell_sigma[k] += sigma[pairs[k][0]][pairs[k][1]] / n_q;
          }
        const auto &x = at_nodes.get_quadrature_points();
        for (unsigned k = 0; k < 2; ++k)
          for (unsigned j = 0; j < 2; ++j)
            for (unsigned i = 0; i < 2; ++i)
              {
                // VTK's vertex order of a hexahedron.
                const unsigned corner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                               {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
                for (const auto &c : corner)
                  {
                    const unsigned n = (i + c[0]) + 3 * ((j + c[1]) + 3 * (k + c[2]));
                    data.points.push_back({{x[n][0], x[n][1], x[n][2]}});
                    for (unsigned d = 0; d < 3; ++d)
                      u_values.push_back(u_nodes[n][d]);
                    p_values.push_back(p_nodes[n]);
                  }
                data.line_sizes.push_back(8);
                J.push_back(cell_J);
                stretch.push_back(cell_stretch);
                gamma.push_back(cell_gamma);
                rank.push_back(subdomain);
                for (unsigned s = 0; s < 6; ++s)
                  cauchy[s].push_back(cell_sigma[s]);
              }
      }
    data.vector_fields.emplace_back("u", u_values);
    data.fields.emplace_back("p_kPa", p_values);
    data.cell_fields.emplace_back("J", J);
    data.cell_fields.emplace_back("fiber_stretch", stretch);
    data.cell_fields.emplace_back("gamma", gamma);
    data.cell_fields.emplace_back("rank", rank);
    for (unsigned s = 0; s < 6; ++s)
      data.cell_fields.emplace_back(labels[s], cauchy[s]);
    return data;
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

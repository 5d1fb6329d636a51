#include <myocem/base/input_error.h>
#include <myocem/fibers/laplace_fibers.h>
#include <myocem/fibers/section_seeds.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/boost_adaptors/bounding_box.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/sparsity_tools.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>
#include <deal.II/numerics/rtree.h>
#include <deal.II/numerics/vector_tools.h>

#include <boost/geometry/index/rtree.hpp>

#include <algorithm>
#include <array>
#include <set>
#include <cmath>
#include <map>
#include <optional>
#include <random>
#include <sstream>

namespace myocem::fibers
{
  using namespace dealii;

  namespace
  {
    /// Where a point needs another rank's cells (LaplaceFibers::advance()).
    struct Pending
    {
      dealii::Point<3> X;
    };

    BoundingBox<3> box_of(const dealii::Point<3> &X) { return BoundingBox<3>(std::make_pair(X, X)); }
  } // namespace

  /// The potential on this rank's cells and what it takes to evaluate it.
  struct LaplaceFibers::Field
  {
    MPI_Comm                                comm;
    unsigned                                rank, n_ranks;
    parallel::distributed::Triangulation<3> mesh;
    FE_Q<3>                                 fe;
    DoFHandler<3>                           dofs;
    MappingQ1<3>                            mapping;
    TrilinosWrappers::MPI::Vector           phi; ///< with the values of the ghost cells
    /// The owned and ghost cells (level, index) by their bounding boxes.
    using CellEntry = std::pair<BoundingBox<3>, std::pair<int, int>>;
    RTree<CellEntry> cells;
    /// Every rank's boxes around its owned cells, one per coarse cell in
    /// which it owns cells (ranks without cells: none).
    using RankEntry = std::pair<BoundingBox<3>, unsigned>;
    RTree<RankEntry>                             ranks;
    BoundingBox<3>                               body_box;
    std::function<bool(types::material_id)>      is_muscle;
    mutable std::vector<types::global_dof_index> indices; ///< scratch of evaluate(), sized once
    bool                                         ghosts = true; ///< answer from ghost cells (Parameters)

    Field(const MPI_Comm c, const unsigned degree)
      : comm(c)
      , rank(Utilities::MPI::this_mpi_process(c))
      , n_ranks(Utilities::MPI::n_mpi_processes(c))
      , mesh(c)
      , fe(degree)
      , dofs(mesh)
    {}

    /// The cells of this rank (owned or ghost) that hold @p X within
    /// @p tolerance in their unit cell, with the point there.
    template <typename Visit>
    void for_cells_around(const dealii::Point<3> &X, const double tolerance, const Visit &visit) const
    {
      for (auto it = cells.qbegin(boost::geometry::index::intersects(box_of(X))); it != cells.qend(); ++it)
        {
          const Triangulation<3>::active_cell_iterator c(&mesh, it->second.first, it->second.second);
          try
            {
              const dealii::Point<3> u = mapping.transform_real_to_unit_cell(c, X);
              if (GeometryInfo<3>::is_inside_unit_cell(u, tolerance))
                visit(c, u);
            }
          catch (const Mapping<3>::ExcTransformationFailed &)
            {}
        }
    }

    /// The cells of this rank that hold a point (within 1e-10 in their unit
    /// cell): how many, whether one is owned, and the one of lowest CellId,
    /// which gives the point's values.
    struct Holders
    {
      unsigned                               count = 0;
      bool                                   owned = false;
      Triangulation<3>::active_cell_iterator lowest;
      dealii::Point<3>                       unit; ///< the point in lowest's unit cell
    };
    Holders holders(const dealii::Point<3> &X) const
    {
      Holders h;
      for_cells_around(X, 1e-10, [&](const Triangulation<3>::active_cell_iterator &c, const dealii::Point<3> &u) {
        h.owned = h.owned || c->is_locally_owned();
        if (h.count++ == 0 || c->id() < h.lowest->id())
          h.lowest = c, h.unit = u;
      });
      return h;
    }

    /// How far inside its unit cell a point of a ghost cell must lie for
    /// this rank to answer it: then no other cell holds it within the
    /// 1e-10 of holders(), and its owner would answer from the same cell.
    static constexpr double ghost_interior = 1e-6;

    /// The values at @p X if this rank can give them: X lies in one of its
    /// owned cells (then all cells that hold it are owned or ghosts here,
    /// and the one of lowest CellId answers), or well inside one of its
    /// ghost cells alone (unless @p owned_only), or in no rank's cells. A
    /// ghost cell's answer is the owner's to the bit: the same vertices, the
    /// same unit point and the ghost values of φ, which are copies of the
    /// owner's. Another rank's question is answered by the owners alone, so
    /// that a streamline moves to the rank whose cells it has entered.
    bool local(const dealii::Point<3> &X, Value &v, const bool owned_only = false) const
    {
      const Holders h = holders(X);
      if (h.owned || (h.count == 1 && ghosts && !owned_only &&
                      GeometryInfo<3>::is_inside_unit_cell(h.unit, -ghost_interior)))
        {
          const auto [value, gradient] = evaluate(h.lowest, GeometryInfo<3>::project_to_unit_cell(h.unit));
          v.where    = is_muscle(h.lowest->material_id()) ? Value::muscle : Value::body;
          v.phi      = value;
          v.gradient = gradient;
          return true;
        }
      if (h.count > 0)
        return false;
      for (auto it = ranks.qbegin(boost::geometry::index::intersects(box_of(X))); it != ranks.qend(); ++it)
        if (it->second != rank)
          return false;
      v.where = Value::outside;
      return true;
    }

    /// The owner of the ghost cell of lowest CellId that holds @p X, if no
    /// owned cell of this rank holds it; else n_ranks.
    unsigned ghost_owner(const dealii::Point<3> &X) const
    {
      const Holders h = holders(X);
      return h.count > 0 && !h.owned ? h.lowest->subdomain_id() : n_ranks;
    }

    /// φ and ∇φ at the unit point @p unit of @p cell: the trilinear map's
    /// Jacobian from the vertices, the Q_k shape functions at the point.
    std::pair<double, Tensor<1, 3>> evaluate(const Triangulation<3>::active_cell_iterator &cell,
                                             const dealii::Point<3> &unit) const
    {
      Tensor<2, 3> J;
      for (unsigned v = 0; v < 8; ++v)
        {
          Tensor<1, 3> g;
          for (unsigned d = 0; d < 3; ++d)
            {
              double value = 1;
              for (unsigned e = 0; e < 3; ++e)
                {
                  const bool upper = (v >> e) & 1;
                  value *= e == d ? (upper ? 1.0 : -1.0) : (upper ? unit[e] : 1 - unit[e]);
                }
              g[d] = value;
            }
          J += outer_product(cell->vertex(v), g);
        }
      const Tensor<2, 3> J_inv_T = transpose(invert(J));
      const typename DoFHandler<3>::active_cell_iterator dof_cell(&mesh, cell->level(), cell->index(), &dofs);
      indices.resize(fe.n_dofs_per_cell());
      dof_cell->get_dof_indices(indices);
      double       value = 0;
      Tensor<1, 3> grad;
      for (unsigned i = 0; i < fe.n_dofs_per_cell(); ++i)
        {
          value += phi[indices[i]] * fe.shape_value(i, unit);
          grad += phi[indices[i]] * fe.shape_grad(i, unit);
        }
      return {value, J_inv_T * grad};
    }
  };

  /// One direction of a seed's streamline, as far as it has come on this
  /// rank: nodes first, first + 1, ... of the direction. A tracer moves to
  /// the rank whose cells its streamline enters, with its last two nodes
  /// and the values of the step under way; each rank keeps the piece it
  /// traced (LaplaceFibers::trace_block()).
  struct LaplaceFibers::Tracer
  {
    std::size_t                                     seed; ///< of all seeds
    double                                          sign;
    std::size_t                                     max_nodes;
    std::size_t                                     first = 0; ///< number of nodes[0] along the direction
    unsigned                                        hop   = 0; ///< moves so far
    std::vector<dealii::Point<3>>                   nodes;
    std::vector<std::pair<dealii::Point<3>, Value>> answers; ///< at the points of the step under way (any rank's)
  };

  LaplaceFibers::LaplaceFibers(const MeshMaker &make_mesh, const Parameters &p, const MPI_Comm comm)
    : field(std::make_unique<Field>(comm, std::max(1u, p.degree)))
    , parameters(p)
  {
    if (!(p.ds > 0) || p.n_fibers == 0 || p.degree == 0)
      throw InputError("Laplace fibers need a node spacing > 0, at least one fiber and an element degree >= 1");
    Field &F = *field;
    make_mesh(F.mesh);
    F.mesh.refine_global(p.refinements);
    F.is_muscle = [this](const types::material_id id) { return is_muscle(id); };
    F.ghosts    = p.trace_in_ghost_cells;
    const auto boundary = F.mesh.get_boundary_ids();
    for (const auto id : {p.origin, p.insertion})
      if (std::find(boundary.begin(), boundary.end(), id) == boundary.end())
        throw InputError("the muscle mesh has no surface with tag " + std::to_string(id) +
                         " (the origin and the insertion of the fibers)");
    // The volumes: of the coarse cells, which every rank has.
    std::set<types::material_id> present;
    for (const auto &cell : F.mesh.cell_iterators_on_level(0))
      present.insert(cell->material_id());
    bool has_muscle = false;
    for (const auto id : present)
      has_muscle = has_muscle || is_muscle(id);
    for (const auto id : p.muscle_volumes)
      if (!present.count(id))
        throw InputError("the muscle mesh has no volume with tag " + std::to_string(id) + " (a muscle volume tag)");
    if (!has_muscle)
      throw InputError("the muscle mesh has no volume with a muscle tag");

    // The cells of this rank, and every rank's boxes: one around its owned
    // cells in each coarse cell, so that a point near a rank's cells but
    // outside the body is less often in another rank's box (a box per rank
    // took a round of messages per bisection step of an exit through the
    // surface). There are about as many as coarse cells, which every rank
    // holds anyway.
    std::vector<Field::CellEntry>                       entries;
    std::map<types::coarse_cell_id, std::array<double, 6>> owned_boxes;
    for (const auto &cell : F.mesh.active_cell_iterators())
      if (cell->is_locally_owned() || cell->is_ghost())
        {
          auto box = cell->bounding_box();
          box.extend(1e-8 * cell->diameter());
          entries.emplace_back(box, std::make_pair(cell->level(), cell->index()));
          if (cell->is_locally_owned())
            {
              auto &c = owned_boxes.emplace(cell->id().get_coarse_cell_id(),
                                            std::array<double, 6>{{1e300, 1e300, 1e300, -1e300, -1e300, -1e300}})
                          .first->second;
              for (unsigned d = 0; d < 3; ++d)
                {
                  c[d]     = std::min(c[d], box.lower_bound(d));
                  c[d + 3] = std::max(c[d + 3], box.upper_bound(d));
                }
            }
        }
    F.cells = pack_rtree(entries);
    std::vector<double> corners;
    for (const auto &[tree, c] : owned_boxes)
      corners.insert(corners.end(), c.begin(), c.end());
    std::vector<Field::RankEntry> rank_boxes;
    double                        lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    const auto                    all   = Utilities::MPI::all_gather(comm, corners);
    for (unsigned r = 0; r < all.size(); ++r)
      for (std::size_t k = 0; k + 6 <= all[r].size(); k += 6)
        {
          const double *c = &all[r][k];
          rank_boxes.emplace_back(
            BoundingBox<3>(std::make_pair(dealii::Point<3>(c[0], c[1], c[2]), dealii::Point<3>(c[3], c[4], c[5]))), r);
          for (unsigned d = 0; d < 3; ++d)
            lo[d] = std::min(lo[d], c[d]), hi[d] = std::max(hi[d], c[d + 3]);
        }
    F.ranks    = pack_rtree(rank_boxes);
    F.body_box = BoundingBox<3>(std::make_pair(dealii::Point<3>(lo[0], lo[1], lo[2]), dealii::Point<3>(hi[0], hi[1], hi[2])));

    // Δφ = 0 with φ = 0 and 1 on the ends: CG with AMG over the ranks.
    F.dofs.distribute_dofs(F.fe);
    const IndexSet owned    = F.dofs.locally_owned_dofs();
    IndexSet       relevant;
    DoFTools::extract_locally_relevant_dofs(F.dofs, relevant);
    AffineConstraints<double> constraints(relevant);
    VectorTools::interpolate_boundary_values(F.mapping, F.dofs, p.origin, Functions::ZeroFunction<3>(), constraints);
    VectorTools::interpolate_boundary_values(F.mapping, F.dofs, p.insertion, Functions::ConstantFunction<3>(1.0),
                                             constraints);
    constraints.close();
    DynamicSparsityPattern dsp(relevant);
    DoFTools::make_sparsity_pattern(F.dofs, dsp, constraints, false);
    SparsityTools::distribute_sparsity_pattern(dsp, owned, comm, relevant);
    TrilinosWrappers::SparseMatrix matrix;
    matrix.reinit(owned, owned, dsp, comm);
    TrilinosWrappers::MPI::Vector rhs(owned, comm), solution(owned, comm);
    const QGauss<3>               quadrature(p.degree + 1);
    FEValues<3>                   fe_values(F.mapping, F.fe, quadrature, update_gradients | update_JxW_values);
    const unsigned                n = F.fe.n_dofs_per_cell();
    FullMatrix<double>            local(n, n);
    Vector<double>                local_rhs(n);
    std::vector<types::global_dof_index> indices(n);
    for (const auto &cell : F.dofs.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          fe_values.reinit(cell);
          local     = 0;
          local_rhs = 0;
          for (unsigned q = 0; q < quadrature.size(); ++q)
            for (unsigned i = 0; i < n; ++i)
              for (unsigned j = 0; j < n; ++j)
                local(i, j) += fe_values.shape_grad(i, q) * fe_values.shape_grad(j, q) * fe_values.JxW(q);
          cell->get_dof_indices(indices);
          constraints.distribute_local_to_global(local, local_rhs, indices, matrix, rhs);
        }
    matrix.compress(VectorOperation::add);
    rhs.compress(VectorOperation::add);
    TrilinosWrappers::PreconditionAMG                 amg;
    TrilinosWrappers::PreconditionAMG::AdditionalData amg_data;
    amg_data.elliptic              = true;
    amg_data.higher_order_elements = p.degree > 1;
    amg.initialize(matrix, amg_data);
    // As tight as double precision allows: the fibers follow φ over
    // hundreds of steps, and must not depend on how the ranks split it.
    SolverControl                           control(10000, 1e-14 * std::max(1.0, rhs.l2_norm()));
    SolverCG<TrilinosWrappers::MPI::Vector> cg(control);
    cg.solve(matrix, solution, rhs, amg);
    constraints.distribute(solution);
    F.phi.reinit(owned, relevant, comm);
    F.phi = solution;
  }

  LaplaceFibers::~LaplaceFibers() = default;

  MPI_Comm LaplaceFibers::communicator() const { return field->comm; }

  std::vector<LaplaceFibers::Value> LaplaceFibers::values(const std::vector<dealii::Point<3>> &points) const
  {
    std::vector<unsigned> answered_by;
    return values(points, answered_by);
  }

  std::vector<LaplaceFibers::Value> LaplaceFibers::values(const std::vector<dealii::Point<3>> &points,
                                                          std::vector<unsigned>               &answered_by) const
  {
    const Field       &F = *field;
    std::vector<Value> out(points.size());
    std::vector<char>  decided(points.size(), 0);
    answered_by.assign(points.size(), F.n_ranks);
    // What this rank cannot answer goes to the ranks whose cells come near.
    std::map<unsigned, std::vector<double>>      asked;
    std::map<unsigned, std::vector<std::size_t>> which;
    std::vector<unsigned>                        near;
    for (std::size_t i = 0; i < points.size(); ++i)
      {
        if (F.local(points[i], out[i]))
          {
            decided[i] = 1;
            if (out[i].where != Value::outside)
              answered_by[i] = F.rank;
            continue;
          }
        near.clear(); // a rank may have several boxes there: asked once
        for (auto it = F.ranks.qbegin(boost::geometry::index::intersects(box_of(points[i]))); it != F.ranks.qend();
             ++it)
          if (it->second != F.rank)
            near.push_back(it->second);
        std::sort(near.begin(), near.end());
        near.erase(std::unique(near.begin(), near.end()), near.end());
        for (const unsigned r : near)
          {
            asked[r].insert(asked[r].end(), {points[i][0], points[i][1], points[i][2]});
            which[r].push_back(i);
          }
      }
    // A rank answers where one of its owned cells holds the point: then
    // all such ranks give the same values (those of the lowest CellId).
    std::map<unsigned, std::vector<double>> answers;
    for (const auto &[from, xs] : Utilities::MPI::some_to_some(F.comm, asked))
      {
        auto &a = answers[from];
        for (std::size_t k = 0; k + 3 <= xs.size(); k += 3)
          {
            Value      v;
            const bool known =
              F.local(dealii::Point<3>(xs[k], xs[k + 1], xs[k + 2]), v, true) && v.where != Value::outside;
            a.insert(a.end(), {known ? double(v.where) : 0.0, v.phi, v.gradient[0], v.gradient[1], v.gradient[2]});
          }
      }
    for (const auto &[from, a] : Utilities::MPI::some_to_some(F.comm, answers))
      {
        const auto &list = which.at(from);
        for (std::size_t k = 0; k < list.size(); ++k)
          if (!decided[list[k]] && a[5 * k] > 0)
            {
              Value &v   = out[list[k]];
              v.where    = static_cast<unsigned char>(a[5 * k]);
              v.phi      = a[5 * k + 1];
              v.gradient = Tensor<1, 3>({a[5 * k + 2], a[5 * k + 3], a[5 * k + 4]});
              decided[list[k]] = 1;
              answered_by[list[k]] = from;
            }
      }
    return out; // the rest: outside, as Value's default says
  }

  std::vector<Tensor<1, 3>> LaplaceFibers::directions(const std::vector<dealii::Point<3>> &points) const
  {
    const auto                values_at = values(points);
    std::vector<Tensor<1, 3>> a0(points.size());
    std::string               error;
    for (std::size_t i = 0; i < points.size() && error.empty(); ++i)
      if (values_at[i].where == Value::outside || !(values_at[i].gradient.norm() > 0))
        {
          std::ostringstream s;
          s << "the point (" << points[i] << ") cm lies outside the muscle mesh (fiber direction)";
          error = s.str();
        }
      else
        a0[i] = values_at[i].gradient / values_at[i].gradient.norm();
    if (Utilities::MPI::logical_or(!error.empty(), field->comm))
      throw RunError(error.empty() ? "a point of another rank lies outside the muscle mesh (fiber direction)" : error);
    return a0;
  }

  namespace
  {
    /// The values at @p X from this rank's cells, or RunError naming @p what.
    template <typename Field>
    LaplaceFibers::Value local_value(const Field &F, const dealii::Point<3> &X, const char *what)
    {
      LaplaceFibers::Value v;
      if (!F.local(X, v))
        {
          std::ostringstream s;
          s << "the point (" << X << ") cm lies in another rank's cells (" << what << ")";
          throw RunError(s.str());
        }
      if (v.where == LaplaceFibers::Value::outside)
        {
          std::ostringstream s;
          s << "the point (" << X << ") cm lies outside the muscle mesh (" << what << ")";
          throw RunError(s.str());
        }
      return v;
    }

    /// Two unit vectors that span the plane of normal @p n (unit), the
    /// axes of the section's lattice: the same on every rank.
    std::array<Tensor<1, 3>, 2> in_plane_axes(const Tensor<1, 3> &n)
    {
      Tensor<1, 3> e1 = std::fabs(n[0]) < 0.9 ? Tensor<1, 3>({1, 0, 0}) : Tensor<1, 3>({0, 1, 0});
      e1 -= (e1 * n) * n;
      e1 /= e1.norm();
      return {{e1, cross_product_3d(n, e1)}};
    }
  } // namespace

  double LaplaceFibers::potential(const dealii::Point<3> &X) const { return local_value(*field, X, "potential").phi; }

  Tensor<1, 3> LaplaceFibers::direction(const dealii::Point<3> &X) const
  {
    const Tensor<1, 3> g = local_value(*field, X, "fiber direction").gradient;
    return g / g.norm();
  }

  bool LaplaceFibers::in_muscle(const dealii::Point<3> &X) const
  {
    Value v;
    if (!field->local(X, v))
      throw RunError("LaplaceFibers::in_muscle: the point lies in another rank's cells");
    return v.where == Value::muscle;
  }

  void LaplaceFibers::find_section_plane()
  {
    Field &F = *field;
    if (parameters.section_normal.norm() > 0)
      {
        if (values({parameters.section_point})[0].where != Value::muscle)
          {
            std::ostringstream s;
            s << "the seed section's point (" << parameters.section_point << ") cm lies outside the muscle volumes";
            throw InputError(s.str());
          }
        cover.plane_point  = parameters.section_point;
        cover.plane_normal = parameters.section_normal / parameters.section_normal.norm();
        return;
      }
    // The mean position and mean gradient of the band around φ = 1/2.
    const QGauss<3>           quadrature(2);
    FEValues<3>               fe_values(F.mapping, F.fe, quadrature,
                                        update_values | update_gradients | update_quadrature_points | update_JxW_values);
    std::vector<double>       values_q(quadrature.size());
    std::vector<Tensor<1, 3>> grads(quadrature.size());
    std::vector<double>       sums(7, 0.0); // weight, mean position (3), mean gradient (3)
    for (double band = 0.05; sums[0] == 0 && band <= 0.5; band *= 2)
      {
        std::fill(sums.begin(), sums.end(), 0.0);
        for (const auto &cell : F.dofs.active_cell_iterators())
          if (cell->is_locally_owned() && is_muscle(cell->material_id()))
            {
              fe_values.reinit(cell);
              fe_values.get_function_values(F.phi, values_q);
              fe_values.get_function_gradients(F.phi, grads);
              for (unsigned q = 0; q < quadrature.size(); ++q)
                if (std::fabs(values_q[q] - 0.5) < band)
                  {
                    sums[0] += fe_values.JxW(q);
                    for (unsigned d = 0; d < 3; ++d)
                      {
                        sums[1 + d] += fe_values.JxW(q) * fe_values.quadrature_point(q)[d];
                        sums[4 + d] += fe_values.JxW(q) * grads[q][d];
                      }
                  }
            }
        MPI_Allreduce(MPI_IN_PLACE, sums.data(), int(sums.size()), MPI_DOUBLE, MPI_SUM, F.comm);
      }
    const Tensor<1, 3> normal({sums[4], sums[5], sums[6]});
    if (!(sums[0] > 0) || !(normal.norm() > 0))
      throw RunError("Laplace fibers: the potential has no level set 1/2 in the muscle volumes");
    cover.plane_point  = dealii::Point<3>(sums[1], sums[2], sums[3]) / sums[0];
    cover.plane_normal = normal / normal.norm();
  }

  std::vector<std::array<double, 2>> LaplaceFibers::sample_section(const double h) const
  {
    // In every owned muscle cell that the plane cuts, the lattice points of
    // its projected bounding box inside it; a point on a face between muscle
    // cells that the plane cuts belongs to the one of lowest CellId, so
    // that it is taken once.
    const Field            &F  = *field;
    const dealii::Point<3> &p0 = cover.plane_point;
    const Tensor<1, 3>     &n  = cover.plane_normal;
    const auto [e1, e2] = in_plane_axes(n);
    std::vector<std::array<double, 2>> out;
    const auto cut = [&](const Triangulation<3>::active_cell_iterator &cell) {
      double lo = 1e300, hi = -1e300;
      for (unsigned v = 0; v < 8; ++v)
        lo = std::min(lo, (cell->vertex(v) - p0) * n), hi = std::max(hi, (cell->vertex(v) - p0) * n);
      return is_muscle(cell->material_id()) && !(lo > 0 || hi < 0);
    };
    for (const auto &cell : F.mesh.active_cell_iterators())
      {
        if (!cell->is_locally_owned() || !cut(cell))
          continue;
        double a0 = 1e300, a1 = -1e300, b0 = 1e300, b1 = -1e300;
        for (unsigned v = 0; v < 8; ++v)
          {
            const Tensor<1, 3> r = cell->vertex(v) - p0;
            a0 = std::min(a0, r * e1), a1 = std::max(a1, r * e1);
            b0 = std::min(b0, r * e2), b1 = std::max(b1, r * e2);
          }
        for (long i = long(std::floor(a0 / h)); i <= long(std::ceil(a1 / h)); ++i)
          for (long j = long(std::floor(b0 / h)); j <= long(std::ceil(b1 / h)); ++j)
            {
              const dealii::Point<3> X = p0 + (i * h) * e1 + (j * h) * e2;
              try
                {
                  const dealii::Point<3> u = F.mapping.transform_real_to_unit_cell(cell, X);
                  if (!GeometryInfo<3>::is_inside_unit_cell(u, 1e-12))
                    continue;
                }
              catch (const Mapping<3>::ExcTransformationFailed &)
                {
                  continue;
                }
              bool first = true;
              F.for_cells_around(X, 1e-12, [&](const Triangulation<3>::active_cell_iterator &c, const dealii::Point<3> &) {
                if (c != cell && c->id() < cell->id() && cut(c))
                  first = false;
              });
              if (first)
                out.push_back({{i * h, j * h}});
            }
      }
    return out;
  }

  const std::vector<dealii::Point<3>> &LaplaceFibers::place_seeds()
  {
    Field &F = *field;
    find_section_plane();
    const dealii::Point<3> &p0 = cover.plane_point;
    const Tensor<1, 3>     &n  = cover.plane_normal;
    const auto [e1, e2] = in_plane_axes(n);
    // Extent of the section, a first coarse sampling for its area, then
    // about 50 samples per fiber (at least 40 000, at most 5 million), each
    // rank those in its cells; the ranks place the seeds together.
    double extent = 0;
    for (const auto &cell : F.mesh.active_cell_iterators())
      if (cell->is_locally_owned())
        for (unsigned v = 0; v < 8; ++v)
          extent = std::max(extent, (cell->vertex(v) - p0).norm());
    extent   = Utilities::MPI::max(extent, F.comm);
    double h = extent / 150;
    const double n_coarse = Utilities::MPI::sum(double(sample_section(h).size()), F.comm);
    if (n_coarse == 0)
      throw RunError("Laplace fibers: the section plane misses the muscle volumes");
    const double area   = n_coarse * h * h;
    const double wanted = std::clamp(50.0 * parameters.n_fibers, 4e4, 5e6);
    h                   = std::sqrt(area / wanted);
    std::vector<std::array<long long, 2>> lattice;
    for (const auto &s : sample_section(h))
      lattice.push_back({{std::llround(s[0] / h), std::llround(s[1] / h)}});
    const SectionSeeds placed = place_section_seeds(lattice, parameters.n_fibers, parameters.lloyd_iterations, F.comm);
    cover.samples         = placed.samples;
    cover.area            = placed.samples * h * h;
    cover.mean_spacing    = h * placed.mean_spacing;
    cover.covering_radius = h * placed.covering_radius;
    cover.area_variation  = placed.area_variation;
    seed_offset           = placed.first_seed;
    seed_points.clear();
    for (const auto &s : placed.seeds)
      seed_points.push_back(p0 + (s[0] * h) * e1 + (s[1] * h) * e2);
    return seed_points;
  }

  void LaplaceFibers::advance(Tracer &t) const
  {
    const double ds        = parameters.ds;
    const auto   value_at  = [&](const dealii::Point<3> &X) {
      for (const auto &[Y, v] : t.answers)
        if (Y == X)
          return v;
      Value v;
      if (!field->local(X, v))
        throw Pending{X};
      // Kept for the step under way: if the streamline moves to another
      // rank before the step ends, that rank need not ask for it.
      t.answers.emplace_back(X, v);
      return v;
    };
    const auto d = [&](const dealii::Point<3> &X, Tensor<1, 3> &out) {
      const Value v = value_at(X);
      if (v.where != Value::muscle || !(v.gradient.norm() > 0))
        return false;
      out = t.sign * v.gradient / v.gradient.norm();
      return true;
    };
    // One classical Runge–Kutta step of arc length h; false if a stage
    // or the end leaves the muscle.
    const auto rk4 = [&](const dealii::Point<3> &X, const double h, dealii::Point<3> &next) {
      Tensor<1, 3> k1, k2, k3, k4;
      if (!d(X, k1) || !d(X + 0.5 * h * k1, k2) || !d(X + 0.5 * h * k2, k3) || !d(X + h * k3, k4))
        return false;
      next = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      Tensor<1, 3> dummy;
      return d(next, dummy);
    };
    auto            &nodes = t.nodes;
    dealii::Point<3> next;
    while (t.first + nodes.size() < t.max_nodes && rk4(nodes.back(), ds, next))
      {
        nodes.push_back(next);
        t.answers.clear();
      }
    // The exit: bisection on the length of a last step along the streamline.
    double           lo = 0, hi = 1;
    dealii::Point<3> end = nodes.back(), trial;
    while (hi - lo > 1e-4)
      {
        const double mid = 0.5 * (lo + hi);
        if (rk4(nodes.back(), mid * ds, trial))
          lo = mid, end = trial;
        else
          hi = mid;
      }
    if (lo > 0)
      {
        // A last segment shorter than ds / 2: the node before it moves
        // back along the streamline, halfway.
        dealii::Point<3> moved;
        const bool       move = lo < 0.5 && nodes.size() >= 2 && rk4(nodes[nodes.size() - 2], 0.5 * (1 + lo) * ds, moved);
        if (move)
          nodes.back() = moved;
        nodes.push_back(end);
      }
    t.answers.clear();
  }

  std::vector<LaplaceFibers::Traced> LaplaceFibers::trace_block()
  {
    if (cover.samples == 0) // not placed yet (the count is that of all ranks)
      place_seeds();
    const Field &F = *field;
    // Both directions of every seed of the block at once. Each round, every
    // rank follows the streamlines it holds as far as its owned and ghost
    // cells reach; a streamline that needs a point beyond them moves, with
    // its last two nodes and the values of the step under way, to the owner
    // of the ghost cell its step starts in, or, if that cell is owned here,
    // asks for the point and moves to the rank that answered. This rank
    // keeps the piece it has traced; the pieces go to the seed's block rank
    // at the end.
    std::vector<Tracer> active, pieces;
    for (std::size_t s = 0; s < seed_points.size(); ++s)
      for (const double sign : {-1.0, 1.0})
        {
          double extent = 0;
          for (unsigned v = 0; v < 8; ++v)
            extent = std::max(extent, (F.body_box.vertex(v) - seed_points[s]).norm());
          Tracer t;
          t.seed      = seed_offset + s;
          t.sign      = sign;
          t.max_nodes = std::size_t(20 * extent / parameters.ds) + 10;
          t.nodes     = {seed_points[s]};
          active.push_back(std::move(t));
        }
    cover.tracing_rounds = 0;
    for (;; ++cover.tracing_rounds)
      {
        std::map<unsigned, std::vector<double>> moving;
        // This rank keeps its piece; the tracer goes on from the last two
        // nodes (the last step starts at one, and the node before it may
        // move at the exit).
        const auto move = [&](Tracer &t, const unsigned to) {
          const std::size_t keep = std::min<std::size_t>(2, t.nodes.size());
          auto             &out  = moving[to];
          out.insert(out.end(), {double(t.seed), t.sign, double(t.max_nodes), double(t.first + t.nodes.size() - keep),
                                 double(t.hop + 1), double(keep), double(t.answers.size())});
          for (std::size_t k = t.nodes.size() - keep; k < t.nodes.size(); ++k)
            out.insert(out.end(), {t.nodes[k][0], t.nodes[k][1], t.nodes[k][2]});
          for (const auto &[X, v] : t.answers)
            out.insert(out.end(),
                       {X[0], X[1], X[2], double(v.where), v.phi, v.gradient[0], v.gradient[1], v.gradient[2]});
          t.answers.clear();
          pieces.push_back(std::move(t));
        };
        std::vector<dealii::Point<3>> needed;
        std::vector<Tracer>           waiting;
        for (auto &t : active)
          try
            {
              advance(t);
              pieces.push_back(std::move(t));
            }
          catch (const Pending &p)
            {
              // A step that starts in a ghost cell goes on at the cell's
              // owner, which holds the cells around it, without asking:
              // so a streamline along a boundary between the ranks stays
              // on one of them, and the exit at the surface is found by
              // the owner of the cells there (a point outside the body
              // near another rank's cells takes a round to decide).
              const unsigned owner = F.ghosts ? F.ghost_owner(t.nodes.back()) : F.n_ranks;
              if (owner < F.n_ranks)
                move(t, owner);
              else
                {
                  needed.push_back(p.X);
                  waiting.push_back(std::move(t));
                }
            }
        active.clear();
        if (!Utilities::MPI::logical_or(!needed.empty() || !moving.empty(), F.comm))
          break;
        std::vector<unsigned> answered_by;
        const auto            got = values(needed, answered_by);
        for (std::size_t i = 0; i < needed.size(); ++i)
          {
            Tracer &t = waiting[i];
            t.answers.emplace_back(needed[i], got[i]);
            if (answered_by[i] >= F.n_ranks || answered_by[i] == F.rank)
              active.push_back(std::move(t));
            else
              move(t, answered_by[i]);
          }
        for (const auto &[from, in] : Utilities::MPI::some_to_some(F.comm, moving))
          for (std::size_t k = 0; k < in.size();)
            {
              Tracer t;
              t.seed                = std::size_t(in[k]);
              t.sign                = in[k + 1];
              t.max_nodes           = std::size_t(in[k + 2]);
              t.first               = std::size_t(in[k + 3]);
              t.hop                 = unsigned(in[k + 4]);
              const std::size_t n   = std::size_t(in[k + 5]);
              const std::size_t n_a = std::size_t(in[k + 6]);
              k += 7;
              for (std::size_t i = 0; i < n; ++i, k += 3)
                t.nodes.emplace_back(in[k], in[k + 1], in[k + 2]);
              for (std::size_t i = 0; i < n_a; ++i, k += 8)
                {
                  Value v;
                  v.where    = static_cast<unsigned char>(in[k + 3]);
                  v.phi      = in[k + 4];
                  v.gradient = Tensor<1, 3>({in[k + 5], in[k + 6], in[k + 7]});
                  t.answers.emplace_back(dealii::Point<3>(in[k], in[k + 1], in[k + 2]), v);
                }
              active.push_back(std::move(t));
            }
      }
    // Every move begins a piece on the rank it goes to.
    const std::size_t moves =
      std::count_if(pieces.begin(), pieces.end(), [](const Tracer &t) { return t.hop > 0; });
    cover.tracing_moves = Utilities::MPI::sum(moves, F.comm);
    // The pieces to the seeds' block ranks, which put them together in the
    // order of their moves (a later piece overwrites the two nodes it began
    // with: the last may have moved at the exit).
    std::map<unsigned, std::vector<double>> to_block;
    const std::size_t                       N = parameters.n_fibers;
    for (const auto &t : pieces)
      {
        auto &out = to_block[block_rank_of(t.seed, N, F.n_ranks)];
        out.insert(out.end(), {double(t.seed), t.sign, double(t.hop), double(t.first), double(t.nodes.size())});
        for (const auto &x : t.nodes)
          out.insert(out.end(), {x[0], x[1], x[2]});
      }
    std::vector<std::map<unsigned, std::pair<std::size_t, std::vector<dealii::Point<3>>>>> parts(2 * seed_points.size());
    for (const auto &[from, in] : Utilities::MPI::some_to_some(F.comm, to_block))
      for (std::size_t k = 0; k < in.size();)
        {
          const std::size_t s = std::size_t(in[k]) - seed_offset, n = std::size_t(in[k + 4]);
          auto &part = parts[2 * s + (in[k + 1] > 0 ? 1 : 0)][unsigned(in[k + 2])];
          part.first = std::size_t(in[k + 3]);
          k += 5;
          for (std::size_t i = 0; i < n; ++i, k += 3)
            part.second.emplace_back(in[k], in[k + 1], in[k + 2]);
        }
    std::vector<std::vector<dealii::Point<3>>> directions(2 * seed_points.size());
    for (std::size_t d = 0; d < parts.size(); ++d)
      for (const auto &[hop, part] : parts[d])
        {
          auto &nodes = directions[d];
          nodes.resize(part.first + part.second.size());
          std::copy(part.second.begin(), part.second.end(), nodes.begin() + part.first);
        }
    // The fibers, and φ along them (one round for all) for the junctions.
    std::vector<Traced>           out;
    std::vector<dealii::Point<3>> all_nodes;
    for (std::size_t s = 0; s < seed_points.size(); ++s)
      {
        const auto &backward = directions[2 * s];
        const auto &forward  = directions[2 * s + 1];
        Fiber       f;
        for (auto it = backward.rbegin(); it != backward.rend(); ++it)
          f.nodes.push_back({{(*it)[0], (*it)[1], (*it)[2]}});
        for (std::size_t i = 1; i < forward.size(); ++i)
          f.nodes.push_back({{forward[i][0], forward[i][1], forward[i][2]}});
        if (f.nodes.size() < 3)
          continue; // a seed at the very surface; its fiber has no length
        for (const auto &x : f.nodes)
          all_nodes.emplace_back(x[0], x[1], x[2]);
        out.push_back({seed_offset + s, std::move(f)});
      }
    const auto along = values(all_nodes);
    std::size_t k    = 0;
    for (auto &[s, f] : out)
      {
        // The junction where φ reaches 0.5 + band (U - 1/2).
        std::mt19937_64 g(std::uint64_t(parameters.seed) * 1000003ULL + s);
        const double    U      = ((g() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
        const double    target = 0.5 + parameters.junction_band * (U - 0.5);
        const auto      arc    = f.arc_lengths();
        double          prev   = along[k].phi;
        f.nmj                  = prev >= target ? 0 : arc.back();
        for (std::size_t i = 1; i < f.nodes.size(); ++i)
          {
            const double now = along[k + i].phi;
            if (prev < target && now >= target)
              {
                f.nmj = arc[i - 1] + (target - prev) / (now - prev) * (arc[i] - arc[i - 1]);
                break;
              }
            prev = now;
          }
        k += f.nodes.size();
      }
    // The nodes and junctions to 1e-8 cm (0.1 nm): φ, and so the traced
    // nodes, differ by round-off (about 1e-14 cm) with the number of ranks
    // that solved for it, and the coupled model is that sensitive (a node on
    // a face between cells takes its kinematics from one of them). Rounded,
    // the fibers are the same bits on any rank count, but for a coordinate
    // within round-off of a rounding boundary (odds of about 2e-6 each).
    const auto round = [](const double x) { return std::round(x * 1e8) / 1e8; };
    for (auto &[s, f] : out)
      {
        for (auto &x : f.nodes)
          for (auto &c : x)
            c = round(c);
        f.nmj = round(f.nmj);
      }
    return out;
  }

  namespace
  {
    void pack_fiber(std::vector<double> &packed, const std::size_t number, const Fiber &f)
    {
      packed.insert(packed.end(), {double(number), f.nmj, double(f.nodes.size())});
      for (const auto &x : f.nodes)
        packed.insert(packed.end(), x.begin(), x.end());
    }

    /// The fibers of pack_fiber()s back to back, by number.
    template <typename Take>
    void unpack_fibers(const std::vector<double> &packed, const unsigned type, const Take &take)
    {
      for (std::size_t k = 0; k < packed.size();)
        {
          Fiber             f;
          const std::size_t number = std::size_t(packed[k]);
          f.nmj                    = packed[k + 1];
          f.type                   = type;
          const std::size_t n      = std::size_t(packed[k + 2]);
          k += 3;
          for (std::size_t i = 0; i < n; ++i, k += 3)
            f.nodes.push_back({{packed[k], packed[k + 1], packed[k + 2]}});
          take(number, std::move(f));
        }
    }
  } // namespace

  std::vector<Fiber> LaplaceFibers::trace()
  {
    std::vector<double> packed;
    for (const auto &t : trace_block())
      pack_fiber(packed, t.seed, t.fiber);
    std::vector<Fiber> all;
    for (const auto &part : Utilities::MPI::all_gather(field->comm, packed))
      unpack_fibers(part, Fiber().type, [&](std::size_t, Fiber &&f) { all.push_back(std::move(f)); });
    return all;
  }

  LaplaceFiberCatalog::LaplaceFiberCatalog(const std::shared_ptr<LaplaceFibers> &laplace, const unsigned fiber_type,
                                           const MPI_Comm comm)
    : type(fiber_type)
  {
    // Each rank traces its block of the seeds; a seed whose fiber has no
    // length gives none, as in LaplaceFibers::trace().
    auto  traced = laplace->trace_block();
    Share mine;
    for (auto &t : traced)
      {
        t.fiber.type = type;
        mine.add(t.fiber, static_cast<long long>(t.seed));
      }
    combine(mine, comm);
    // The fibers go to the ranks of their blocks of the numbering.
    unsigned long long count = traced.size(), before = 0;
    MPI_Exscan(&count, &before, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
    if (Utilities::MPI::this_mpi_process(comm) == 0)
      before = 0;
    const unsigned                          ranks = Utilities::MPI::n_mpi_processes(comm);
    std::map<unsigned, std::vector<double>> send;
    for (std::size_t k = 0; k < traced.size(); ++k)
      {
        const std::size_t f = std::size_t(before) + k;
        pack_fiber(send[block_rank_of(f, n_fibers(), ranks)], f, traced[k].fiber);
      }
    traced.clear();
    for (const auto &[from, packed] : Utilities::MPI::some_to_some(comm, send))
      unpack_fibers(packed, type, [&](const std::size_t f, Fiber &&x) { kept.emplace(f, std::move(x)); });
  }

  void LaplaceFiberCatalog::localize(const std::vector<dealii::BoundingBox<3>> &regions,
                                     const std::vector<std::size_t> &fibers, const MPI_Comm comm) const
  {
    RemadeFiberCatalog::localize(regions, fibers, comm);
    fetch_known(comm);
  }

  void LaplaceFiberCatalog::fetch_known(const MPI_Comm comm) const
  {
    const auto known = known_fibers();
    for (auto it = kept.begin(); it != kept.end();)
      if (std::binary_search(known.begin(), known.end(), it->first))
        ++it;
      else
        it = kept.erase(it);
    const unsigned                               ranks = Utilities::MPI::n_mpi_processes(comm);
    std::map<unsigned, std::vector<std::size_t>> asked;
    for (const auto f : known)
      if (!kept.count(f))
        asked[block_rank_of(f, n_fibers(), ranks)].push_back(f);
    std::map<unsigned, std::vector<double>> answers;
    for (const auto &[from, list] : Utilities::MPI::some_to_some(comm, asked))
      for (const auto f : list)
        pack_fiber(answers[from], f, kept.at(f));
    for (const auto &[from, packed] : Utilities::MPI::some_to_some(comm, answers))
      unpack_fibers(packed, type, [&](const std::size_t f, Fiber &&x) { kept.emplace(f, std::move(x)); });
  }

  const Fiber *LaplaceFiberCatalog::kept_fiber(const std::size_t f) const
  {
    const auto it = kept.find(f);
    return it == kept.end() ? nullptr : &it->second;
  }

  Fiber LaplaceFiberCatalog::remake(const std::size_t f) const
  {
    // Every fiber this rank knows is kept (fetch_known()); no potential is
    // left to trace one again from.
    throw std::logic_error("Laplace fiber catalog: fiber " + std::to_string(f) +
                           " is not kept on this rank (localize() first)");
  }

  std::size_t LaplaceFiberCatalog::own_bytes() const
  {
    std::size_t bytes = 0;
    for (const auto &[f, x] : kept)
      bytes += sizeof(f) + sizeof(x) + 64 + x.nodes.capacity() * sizeof(fibers::Point); // a map node's overhead
    return bytes;
  }

} // namespace myocem::fibers

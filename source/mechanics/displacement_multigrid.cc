// Geometric multigrid for the displacement block (displacement_multigrid.h).
#include "displacement_multigrid.h"

#include <myocem/base/input_error.h>

#include <deal.II/fe/fe_q.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/trilinos_sparsity_pattern.h>
#include <deal.II/multigrid/mg_tools.h>

#include <cmath>
#include <map>
#include <set>
#include <string>

namespace myocem::mechanics
{
  DisplacementMultigrid::DisplacementMultigrid(const DoFHandler<3> &mixed, const types::global_dof_index n_u,
                                               const IndexSet &owned_u, const MPI_Comm comm,
                                               const bool single_precision)
    : mixed(mixed)
    , n_u(n_u)
    , owned_u(owned_u)
    , comm(comm)
    , single_precision(single_precision)
    , fe_u(FE_Q<3>(2), 3)
    , dof_u(mixed.get_triangulation())
  {
    const auto &mesh = mixed.get_triangulation();
    const unsigned n_levels = mesh.n_global_levels();
    unsigned       not_on_finest = 0;
    for (const auto &cell : mesh.active_cell_iterators())
      if (cell->is_locally_owned() && unsigned(cell->level()) + 1 != n_levels)
        ++not_on_finest;
    if (n_levels < 2 || Utilities::MPI::sum(not_on_finest, comm) > 0)
      throw InputError("Mechanics: entry 'Displacement block preconditioner': geometric multigrid needs a mesh "
                       "refined as a whole at least once (Geometry/Box refinements for the box, Geometry/Mesh "
                       "file refinements for a mesh file, Geometry/Fusiform/Cells across refinements for the "
                       "fusiform shape); this mesh has " +
                       std::to_string(n_levels) + " level(s)" +
                       (n_levels >= 2 ? std::string(" and cells on coarser levels") : std::string()));
    fine_level = n_levels - 1;
    dof_u.distribute_dofs(fe_u);
    dof_u.distribute_mg_dofs();
    prolongation.resize(n_levels);
    level_matrix.resize(fine_level);
    smoother.resize(n_levels);
    level_operator.resize(n_levels);
    x_level.resize(n_levels);
    b_level.resize(n_levels);
    r_level.resize(n_levels);
    for (unsigned l = 0; l < n_levels; ++l)
      {
        const IndexSet &rows = l == fine_level ? owned_u : dof_u.locally_owned_mg_dofs(l);
        x_level[l].reinit(rows, comm);
        b_level[l].reinit(rows, comm);
        r_level[l].reinit(rows, comm);
      }
  }

  DisplacementMultigrid::~DisplacementMultigrid() = default;

  const TrilinosWrappers::SparseMatrix &DisplacementMultigrid::matrix(const unsigned level) const
  {
    return level == fine_level ? *fine : level_matrix[level];
  }

  void DisplacementMultigrid::initialize(const TrilinosWrappers::SparseMatrix &K,
                                         const AffineConstraints<double>      &constraints,
                                         const std::vector<ZeroDisplacement>  &zero,
                                         const NodeBlockMatrix<double>        *K_blocks)
  {
    fine = &K;
    // The constrained dofs of every level: those of the same faces and
    // components as on the active mesh. The prolongations depend on the
    // mesh and on these alone, so they are kept while these stay.
    const bool new_faces = zero != zero_faces;
    if (new_faces)
      {
        zero_faces = zero;
        level_boundary.assign(n_levels(), IndexSet());
        for (unsigned l = 0; l < n_levels(); ++l)
          level_boundary[l].set_size(dof_u.n_dofs(l));
        for (const auto &[boundary, component] : zero)
          {
            std::vector<bool> mask(3, false);
            mask[component] = true;
            MGTools::make_boundary_list(dof_u, std::set<types::boundary_id>{boundary}, level_boundary,
                                        ComponentMask(mask));
          }
      }
    for (unsigned l = fine_level; l >= 1; --l)
      {
        if (new_faces)
          make_prolongation(l, constraints);
        // K_{l-1} = P_l^T K_l P_l
        TrilinosWrappers::SparseMatrix KP;
        matrix(l).mmult(KP, prolongation[l]);
        prolongation[l].Tmmult(level_matrix[l - 1], KP);
      }
    for (unsigned l = 1; l <= fine_level; ++l)
      {
        const auto &A  = matrix(l);
        auto       &op = level_operator[l];
        if (!op) // kept across renewals: the smoother holds a pointer to it
          op = std::make_unique<LevelOperator>();
        op->matrix     = &A;
        if (single_precision && l == fine_level && K_blocks)
          {
            op->blocks.initialize(*K_blocks, comm);
            op->use_blocks = true;
          }
        else
          op->use_blocks = single_precision && op->blocks.initialize(A, comm);
        auto        jacobi = std::make_shared<TrilinosWrappers::PreconditionJacobi>();
        jacobi->initialize(A); // D^-1
        Smoother::AdditionalData data;
        data.degree              = 3; // 2 and 4: the same time per solve at 88 k dofs (doc/scaling.md)
        data.smoothing_range     = 20;
        data.eig_cg_n_iterations = 12;
        data.preconditioner      = jacobi;
        smoother[l]              = std::make_unique<Smoother>();
        smoother[l]->initialize(*op, data);
      }
    coarse = std::make_unique<TrilinosWrappers::SolverDirect>(
      coarse_control, TrilinosWrappers::SolverDirect::AdditionalData(false, "Amesos_Klu"));
    coarse->initialize(level_matrix[0]);
  }

  void DisplacementMultigrid::make_prolongation(const unsigned level, const AffineConstraints<double> &constraints)
  {
    const bool      into_mixed = level == fine_level;
    const IndexSet &rows       = into_mixed ? owned_u : dof_u.locally_owned_mg_dofs(level);
    const IndexSet &columns    = dof_u.locally_owned_mg_dofs(level - 1);
    const auto      row_constrained = [&](const types::global_dof_index i) {
      return into_mixed ? constraints.is_constrained(i) : level_boundary[level].is_element(i);
    };
    const auto &mesh = mixed.get_triangulation();
    const auto &fe   = mixed.get_fe();
    // The u dofs of a cell of the mixed element in the order of fe_u.
    std::vector<unsigned> u_of_mixed(fe.n_dofs_per_cell(), numbers::invalid_unsigned_int);
    for (unsigned i = 0; i < fe.n_dofs_per_cell(); ++i)
      {
        const auto [c, k] = fe.system_to_component_index(i);
        if (c < 3)
          u_of_mixed[i] = fe_u.component_to_system_index(c, k);
      }
    std::vector<types::global_dof_index> mixed_indices(fe.n_dofs_per_cell()), fine_indices(fe_u.n_dofs_per_cell()),
      coarse_indices(fe_u.n_dofs_per_cell());
    // Row by row, from the first cell met that holds the row's dof: the
    // interpolant at a node depends only on the coarse dofs that every
    // parent around it shares, so any of them gives the same row.
    std::map<types::global_dof_index, std::vector<std::pair<types::global_dof_index, double>>> entries;
    for (const auto &cell : dof_u.mg_cell_iterators_on_level(level))
      {
        if (!(into_mixed ? cell->is_active() && cell->is_locally_owned() : cell->is_locally_owned_on_level()))
          continue;
        if (into_mixed)
          {
            const typename DoFHandler<3>::active_cell_iterator active(&mesh, cell->level(), cell->index(), &mixed);
            active->get_dof_indices(mixed_indices);
            for (unsigned i = 0; i < mixed_indices.size(); ++i)
              if (u_of_mixed[i] != numbers::invalid_unsigned_int)
                fine_indices[u_of_mixed[i]] = mixed_indices[i];
          }
        else
          cell->get_mg_dof_indices(fine_indices);
        const auto parent = cell->parent();
        AssertThrow(parent->level_subdomain_id() != numbers::artificial_subdomain_id, ExcInternalError());
        parent->get_mg_dof_indices(coarse_indices);
        unsigned child = 0;
        while (parent->child_index(child) != cell->index())
          ++child;
        const FullMatrix<double> &P = fe_u.get_prolongation_matrix(child);
        for (unsigned i = 0; i < fine_indices.size(); ++i)
          {
            const auto row = fine_indices[i];
            if (!rows.is_element(row) || entries.count(row))
              continue;
            const bool fixed = row_constrained(row);
            auto      &line  = entries[row];
            for (unsigned j = 0; j < coarse_indices.size(); ++j)
              {
                const double v = P(i, j);
                if (std::fabs(v) < 1e-12 || fixed != level_boundary[level - 1].is_element(coarse_indices[j]))
                  continue;
                if (fixed && std::fabs(v - 1) > 1e-12)
                  continue; // a constrained dof keeps only the one at its place
                line.emplace_back(coarse_indices[j], v);
              }
          }
      }
    AssertThrow(entries.size() == rows.n_elements(),
                ExcMessage("geometric multigrid: a level dof without a cell of this rank"));
    TrilinosWrappers::SparsityPattern pattern(rows, columns, comm);
    for (const auto &[row, line] : entries)
      for (const auto &[column, value] : line)
        pattern.add(row, column);
    pattern.compress();
    auto &P = prolongation[level];
    P.reinit(pattern);
    for (const auto &[row, line] : entries)
      for (const auto &[column, value] : line)
        P.set(row, column, value);
    P.compress(VectorOperation::insert);
  }

  void DisplacementMultigrid::v_cycle(const unsigned level, Vector &x, const Vector &b) const
  {
    if (level == 0)
      {
        coarse->solve(x, b);
        return;
      }
    Vector &r = r_level[level];
    smoother[level]->vmult(x, b);
    level_operator[level]->vmult(r, x);
    r.sadd(-1.0, 1.0, b);
    prolongation[level].Tvmult(b_level[level - 1], r);
    v_cycle(level - 1, x_level[level - 1], b_level[level - 1]);
    prolongation[level].vmult(r, x_level[level - 1]);
    x += r;
    smoother[level]->step(x, b);
  }

  void DisplacementMultigrid::vmult(Vector &dst, const Vector &src) const { v_cycle(fine_level, dst, src); }

  unsigned DisplacementMultigrid::n_float_levels(const bool only_mirrored) const
  {
    unsigned n = 0;
    for (const auto &op : level_operator)
      n += op && op->use_blocks && (!only_mirrored || op->blocks.symmetric());
    return n;
  }

  void DisplacementMultigrid::vmult_finest(Vector &dst, const Vector &src) const
  {
    level_operator[fine_level]->vmult(dst, src);
  }
} // namespace myocem::mechanics

// mechanics::QuasiStaticSolver: the assembly of the residual and the
// tangent of the mixed u-p problem (automatic differentiation of the
// material's stress), of the pressure mass matrix, and the active stress at
// the quadrature points with its stretch sensitivity.
#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/timer_section.h>
#include <myocem/mechanics/gmsh_element_data.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include "block_preconditioner.h"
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
#include <map>
#include <ostream>
#include <sstream>
namespace myocem::mechanics
{
  template <typename Number>
  Tensor<2, 3, Number> QuasiStaticSolver::material_stress(const Tensor<2, 3, Number> &C, const std::size_t point,
                                                         const Number &gamma) const
  {
    const Material &m = *q_material[point];
    Tensor<2, 3, Number> S;
    if constexpr (std::is_same_v<Number, double>)
      S = m.stress_value(C, q_fiber_direction[point], gamma);
    else
      S = m.stress(C, q_fiber_direction[point], gamma);
    if (q_pressure_shift[point] != 0)
      S -= q_pressure_shift[point] * invert(C);
    return S;
  }
  template Tensor<2, 3, double>   QuasiStaticSolver::material_stress(const Tensor<2, 3, double> &, std::size_t,
                                                                    const double &) const;
  template Tensor<2, 3, ADNumber> QuasiStaticSolver::material_stress(const Tensor<2, 3, ADNumber> &, std::size_t,
                                                                    const ADNumber &) const;

  using namespace dealii;
  using namespace internal;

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

  void QuasiStaticSolver::assemble(const bool with_matrix)
  {
    const auto  timing = timer_section(timer, with_matrix ? "assemble tangent" : "assemble residual");
    // The shape data of the two base elements (Q2 for every displacement
    // component, the pressure's), not of the system: a third of the
    // gradients to map per cell, and no copy into the system's functions.
    FEValues<3>     disp_values(fe.base_element(0), cell_quadrature, update_gradients | update_JxW_values);
    FEValues<3>     pres_values(fe.base_element(1), cell_quadrature, update_values);
    FEFaceValues<3> face_values(fe, face_quadrature, update_values | update_JxW_values);
    const unsigned     n_dofs = fe.n_dofs_per_cell(), n_q = cell_quadrature.size();
    const bool         with_uu = with_matrix && parameters.linear_solver == LinearSolver::iterative;
    FullMatrix<double> cell_matrix(n_dofs, n_dofs), cell_uu;
    Vector<double>     cell_residual(n_dofs);
    std::vector<types::global_dof_index> dof_indices(n_dofs), u_indices;
    std::vector<unsigned>                u_local, p_local;
    std::vector<types::global_dof_index> p_indices;
    FullMatrix<double>                   cell_up;
    // The direct solver's whole tangent, or the iterative solver's blocks.
    const bool with_whole = with_matrix && parameters.linear_solver == LinearSolver::direct;
    if (with_whole)
      tangent = 0;
    if (with_uu) // with its coupling block B^T
      {
        tangent_uu = 0;
        tangent_up = 0;
      }
    const AffineConstraints<double> no_pressure_constraints; // p carries none
    residual               = 0;
    unconstrained_residual = 0;
    // Shape data by dof: its component, and the gradient (u) or value (p).
    std::vector<unsigned>     comp(n_dofs), base(n_dofs); // base: the function of the base element
    std::vector<Tensor<1, 3>> grad(n_dofs);
    std::vector<double>       value(n_dofs);
    Vector<double>            local_values(n_dofs);
    for (unsigned i = 0; i < n_dofs; ++i)
      {
        comp[i] = fe.system_to_component_index(i).first;
        base[i] = fe.system_to_base_index(i).second;
        if (comp[i] < 3)
          u_local.push_back(i);
        else
          p_local.push_back(i);
      }
    // The tangent's u-u and u-p blocks of a cell (FullMatrix: rows
    // contiguous), accumulated over its points, and the products
    // A : grad(phi_j) at a point.
    const unsigned      nu = u_local.size(), np = p_local.size();
    std::vector<double> AB(with_matrix ? 9 * nu : 0);
    if (with_matrix)
      {
        cell_matrix = 0; // the p-p block stays zero
        cell_uu.reinit(nu, nu);
        cell_up.reinit(nu, np);
      }
    std::size_t point = 0; // index into the quadrature-point data
    for (const auto &cell : dof_handler.active_cell_iterators())
      {
        if (!cell->is_locally_owned())
          continue;
        disp_values.reinit(static_cast<typename Triangulation<3>::cell_iterator>(cell));
        pres_values.reinit(static_cast<typename Triangulation<3>::cell_iterator>(cell));
        cell->get_dof_indices(dof_indices);
        cell->get_dof_values(ghosted, local_values); // u and p of the cell, read once
        cell_residual = 0;
        if (with_matrix)
          {
            cell_uu = 0;
            cell_up = 0;
          }
        for (unsigned q = 0; q < n_q; ++q, ++point)
          {
            // The shape data (every shape function of the system is
            // primitive: one nonzero component), then F = I + grad u and p
            // from them and the cell's values.
            Tensor<2, 3> grad_u;
            double       p = 0;
            for (unsigned i = 0; i < n_dofs; ++i)
              if (comp[i] < 3)
                {
                  grad[i] = disp_values.shape_grad(base[i], q);
                  grad_u[comp[i]] += local_values[i] * grad[i];
                }
              else
                {
                  value[i] = pres_values.shape_value(base[i], q);
                  p += local_values[i] * value[i];
                }
            // P(F) = F (S(C) - p J C^-1) at the point. With the tangent,
            // dP/dF by automatic differentiation over the nine components of
            // F, contracted with the shape gradients below instead of being
            // differentiated through all dofs of the cell; without it, in
            // plain numbers (the residual alone is assembled at every Newton
            // iteration and line-search trial, the tangent rarely).
            Tensor<2, 3> P, F_value = grad_u;
            Tensor<4, 3> A; // dP_ab / dF_cd
            for (unsigned a = 0; a < 3; ++a)
              F_value[a][a] += 1.0;
            if (with_matrix)
              first_piola_with_tangent(F_value, p, point, P, A);
            else
              P = first_piola(F_value, p, point);
            const double       j      = determinant(F_value);
            const Tensor<2, 3> JFinvT = with_matrix ? j * transpose(invert(F_value)) : Tensor<2, 3>(); // dJ/dF
            const double       dx     = disp_values.JxW(q);
            for (unsigned i = 0; i < n_dofs; ++i)
              cell_residual[i] += (comp[i] < 3 ? grad[i] * P[comp[i]] : -(j - 1.0) * value[i]) * dx;
            if (!with_matrix)
              continue;
            // The cell's u-u, u-p and p-u blocks, as dense products whose
            // inner loops run over the u dofs contiguously (vectorized),
            // not dof pair by dof pair:
            //   K_uu(i, j) += grad_i · (A : grad_j)[comp_i] dx,
            //   K_up(i, k) = K_pu(k, i) += -(grad_i · J F^-T[comp_i]) phi_k dx.
            // AB[c][d][j] = (A : grad(phi_j))[c][d]: row c of B_j.
            for (unsigned c = 0; c < 3; ++c)
              for (unsigned d = 0; d < 3; ++d)
                {
                  double *row = &AB[(3 * c + d) * nu];
                  for (unsigned b = 0; b < nu; ++b)
                    {
                      const unsigned      jd = u_local[b], e = comp[jd];
                      const Tensor<1, 3> &g  = grad[jd];
                      row[b] = A[c][d][e][0] * g[0] + A[c][d][e][1] * g[1] + A[c][d][e][2] * g[2];
                    }
                }
            for (unsigned a = 0; a < nu; ++a)
              {
                const unsigned      i  = u_local[a];
                const Tensor<1, 3> &g  = grad[i];
                const double        g0 = g[0] * dx, g1 = g[1] * dx, g2 = g[2] * dx;
                const double       *r0 = &AB[(3 * comp[i]) * nu], *r1 = r0 + nu, *r2 = r1 + nu;
                double             *out = &cell_uu(a, 0);
                for (unsigned b = 0; b < nu; ++b)
                  out[b] += g0 * r0[b] + g1 * r1[b] + g2 * r2[b];
                const double coupling = -(g * JFinvT[comp[i]]) * dx;
                for (unsigned k = 0; k < np; ++k)
                  cell_up(a, k) += coupling * value[p_local[k]];
              }
          }
        // Into the cell matrix (cell dof order); the p-u block is the
        // transpose of the u-p block, the p-p block zero.
        if (with_whole)
          for (unsigned a = 0; a < nu; ++a)
            {
              const unsigned i = u_local[a];
              for (unsigned b = 0; b < nu; ++b)
                cell_matrix(i, u_local[b]) = cell_uu(a, b);
              for (unsigned k = 0; k < np; ++k)
                {
                  cell_matrix(i, p_local[k]) = cell_up(a, k);
                  cell_matrix(p_local[k], i) = cell_up(a, k);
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
        if (with_whole)
          constraints.distribute_local_to_global(cell_matrix, cell_residual, dof_indices, tangent, residual);
        else
          constraints.distribute_local_to_global(cell_residual, dof_indices, residual);
        if (with_uu)
          {
            u_indices.clear();
            for (unsigned a = 0; a < nu; ++a)
              u_indices.push_back(dof_indices[u_local[a]]);
            constraints.distribute_local_to_global(cell_uu, u_indices, tangent_uu);
            p_indices.clear();
            for (const unsigned b : p_local)
              p_indices.push_back(dof_indices[b] - n_u);
            constraints.distribute_local_to_global(cell_up, u_indices, no_pressure_constraints, p_indices,
                                                   tangent_up);
          }
      }
    if (with_whole)
      tangent.compress(VectorOperation::add);
    if (with_uu)
      {
        tangent_uu.compress(VectorOperation::add);
        tangent_up.compress(VectorOperation::add);
      }
    residual.compress(VectorOperation::add);
    unconstrained_residual.compress(VectorOperation::add);
  }

  void QuasiStaticSolver::first_piola_with_tangent(const Tensor<2, 3> &F_value, const double p, const std::size_t point,
                                                   Tensor<2, 3> &P, Tensor<4, 3> &A) const
  {
    Tensor<2, 3, ADNumber> F;
    for (unsigned a = 0; a < 3; ++a)
      for (unsigned b = 0; b < 3; ++b)
        F[a][b] = ADNumber(9, 3 * a + b, F_value[a][b]);
    const Tensor<2, 3, ADNumber> C     = transpose(F) * F;
    const ADNumber               pJ    = p * determinant(F);
    const ADNumber               gamma = active_stress(C, point);
    const Tensor<2, 3, ADNumber> P_ad  = F * (material_stress(C, point, gamma) - pJ * invert(C));
    for (unsigned a = 0; a < 3; ++a)
      for (unsigned b = 0; b < 3; ++b)
        {
          P[a][b] = P_ad[a][b].val();
          for (unsigned c = 0; c < 3; ++c)
            for (unsigned d = 0; d < 3; ++d)
              A[a][b][c][d] = P_ad[a][b].dx(3 * c + d);
        }
  }

  Tensor<2, 3> QuasiStaticSolver::first_piola(const Tensor<2, 3> &F, const double p, const std::size_t point) const
  {
    const Tensor<2, 3> C = transpose(F) * F;
    return F * (material_stress(C, point, active_stress_value(C, point)) -
                p * determinant(F) * invert(C));
  }

  double QuasiStaticSolver::active_stress_value(const Tensor<2, 3> &C, const std::size_t point) const
  {
    if (q_gamma_slope.empty())
      return q_gamma[point];
    const auto &a0     = q_fiber_direction[point];
    const double lambda = std::sqrt(a0 * (C * a0));
    const double gamma  = q_gamma[point] + q_gamma_slope[point] * (lambda - q_lambda_ref[point]);
    return q_gamma_non_negative && gamma < 0 ? 0.0 : gamma;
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
    const ADNumber gamma = q_gamma[point] + q_gamma_slope[point] * (lambda - q_lambda_ref[point]);
    if (q_gamma_non_negative && value_of(gamma) < 0)
      return ADNumber(0.0);
    return gamma;
  }
} // namespace myocem::mechanics

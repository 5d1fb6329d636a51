#ifndef MYOCEM_EMG_VOLUME_CONDUCTOR_H
#define MYOCEM_EMG_VOLUME_CONDUCTOR_H

#include <deal.II/base/mpi_remote_point_evaluation.h>
#include <deal.II/base/point.h>
#include <deal.II/base/tensor.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <mpi.h>

#include <array>
#include <memory>
#include <vector>

namespace myocem::emg
{
  /// Material ids of the conductor's cells.
  enum Material : unsigned char
  {
    muscle = 0,
    fat    = 1
  };

  /// Conductivities of the volume conductor, mS/cm (0.1 S/m).
  struct Conductivities
  {
    double intracellular_along  = 3.0;  ///< bulk sigma_i along the fibers
    double intracellular_across = 0.0;  ///< bulk sigma_i across them
    double extracellular_along  = 5.0;  ///< sigma_e along the fibers
    double extracellular_across = 1.0;  ///< sigma_e across them
    double fat                  = 0.5;  ///< isotropic, in the fat layer
  };

  /**
   * The muscle box [0, L] x [0, W] x [0, H] (cm), with a fat layer of
   * thickness @p fat_cm on its four faces parallel to the x axis (the
   * fiber direction), meshed with hexahedra of edge at most @p cell_cm
   * (the fat layer with whole cells: its thickness must be at least one).
   * Muscle cells get Material::muscle, fat cells Material::fat; the outer
   * faces parallel to x (the skin) get boundary id 1, the end faces 0.
   */
  void make_conductor_mesh(dealii::parallel::distributed::Triangulation<3> &tria, const std::array<double, 3> &box,
                           double fat_cm, double cell_cm);

  /**
   * The extracellular potential phi_e (mV) of active fibers in a volume
   * conductor, the static bidomain equation
   *
   *   div((sigma_i + sigma_e) grad phi_e) = -div(sigma_i grad Vm)  in the muscle,
   *   div(sigma_fat grad phi_e)           = 0                      in the fat,
   *
   * phi_e and the normal current continuous between them, no current
   * through the outer surface, phi_e = 0 at a grounded vertex. The tensors
   * are transversely isotropic about the fiber direction a0. Linear finite
   * elements; the operator is assembled once (the geometry is fixed) and
   * solved by CG with an algebraic multigrid preconditioner set up once.
   *
   * Two sources, both given at fixed source points (fiber nodes) located
   * once in the mesh:
   *  - line sources: the fibers' transmembrane currents as point currents
   *    (uA) at their nodes, the right-hand side sum_k I_k v(x_k);
   *  - bidomain: each mesh vertex takes Vm of the source point nearest to it
   *    (sigma_i acts along the fibers only, so each fiber fills its share of
   *    the cross-section), and the right-hand side is -(sigma_i grad Vm_h,
   *    grad v).
   * Units: x cm, sigma mS/cm, Vm and phi_e mV, currents uA.
   */
  class VolumeConductor
  {
  public:
    /// @p tria must outlive the conductor; @p ground must be one of its vertices.
    VolumeConductor(const dealii::parallel::distributed::Triangulation<3> &tria, const Conductivities &sigma,
                    const dealii::Tensor<1, 3> &fiber_direction, const dealii::Point<3> &ground,
                    double relative_tolerance);
    ~VolumeConductor();

    /// Locates this rank's line-source points (the nodes of its own fibers)
    /// in the mesh, wherever the cells holding them are owned (deal.II's
    /// RemotePointEvaluation): no rank needs the points of the others.
    /// Throws RunError naming the first point outside the mesh. Collective.
    void set_line_sources(const std::vector<dealii::Point<3>> &points);
    /// The reference positions of the vertices whose potential this rank
    /// owns, in the order that set_bidomain_sources() takes.
    std::vector<dealii::Point<3>> own_vertices() const;
    /// The bidomain source: vertex i of own_vertices() takes Vm from entry
    /// @p source[i] of the list that solve_bidomain() is given (the fiber
    /// node nearest to it, found by the caller).
    void set_bidomain_sources(const std::vector<std::size_t> &source);
    /// Locates the probe points, at which probe_values() evaluates phi_e. Collective.
    void set_probe_points(const std::vector<dealii::Point<3>> &points);

    /// phi_e for point currents @p current_uA at this rank's line-source
    /// points (set_line_sources()); they go to the owners of their cells. Collective.
    void solve_line_sources(const std::vector<double> &current_uA);
    /// phi_e for the membrane potential @p vm_mV of the bidomain sources
    /// (set_bidomain_sources()). Collective.
    void solve_bidomain(const std::vector<double> &vm_mV);

    /// phi_e at the probe points, on every rank (mV). Collective.
    std::vector<double> probe_values() const;

    /// The reference positions of this rank's mesh vertices, whose
    /// displacements deform() takes, in the same order.
    const std::vector<dealii::Point<3>> &vertex_points() const { return vertices; }
    /// Moves the vertices by @p displacement (cm, one per vertex_points())
    /// and rebuilds the operator and its preconditioner on the deformed
    /// mesh. The sources and electrodes keep their reference coordinates in
    /// their cells (they move with the tissue), and the conductivity keeps
    /// the reference fiber direction. Collective.
    void deform(const std::vector<dealii::Tensor<1, 3>> &displacement);
    /// The current position of a mesh vertex of this rank's cells.
    dealii::Point<3> current_position(const dealii::DoFHandler<3>::active_cell_iterator &cell, unsigned face,
                                      unsigned vertex) const;

    const dealii::DoFHandler<3>                 &dof_handler() const { return dofs; }
    /// phi_e with the ghost entries of this rank's cells.
    const dealii::TrilinosWrappers::MPI::Vector &potential() const { return ghosted; }
    unsigned                                     last_iterations() const { return iterations; }
    dealii::types::global_dof_index              n_dofs() const { return dofs.n_dofs(); }

    /// The conductivity tensor of a cell (mS/cm): sigma_i + sigma_e in the
    /// muscle (@p intracellular_only: sigma_i alone), sigma_fat in the fat.
    dealii::Tensor<2, 3> conductivity(unsigned char material, bool intracellular_only) const;

  private:
    /// Where @p points (this rank's) lie in the mesh, each in one cell,
    /// whichever rank owns it; throws RunError on every rank if one lies
    /// outside, naming it on its own rank (@p what: "source point", ...). Collective.
    std::unique_ptr<dealii::Utilities::MPI::RemotePointEvaluation<3>>
    locate(const std::vector<dealii::Point<3>> &points, const char *what) const;
    void                 setup_system();
    void                 assemble();
    void                 solve();

    MPI_Comm                                  comm;
    Conductivities                            sigma;
    dealii::Tensor<1, 3>                      a0;
    double                                    tolerance;
    dealii::FE_Q<3>                           fe;
    dealii::DoFHandler<3>                     dofs;
    dealii::IndexSet                          owned, relevant;
    dealii::AffineConstraints<double>         constraints; ///< the grounded vertex
    dealii::TrilinosWrappers::SparseMatrix    system, intracellular; ///< (sigma grad, grad); (sigma_i grad, grad) unconstrained
    dealii::TrilinosWrappers::PreconditionAMG amg;
    dealii::TrilinosWrappers::MPI::Vector     rhs, solution, ghosted;
    // The displacement of the mesh (deformed geometry): linear vector field.
    dealii::FESystem<3>                       vector_fe;
    dealii::DoFHandler<3>                     vector_dofs;
    dealii::TrilinosWrappers::MPI::Vector     displacement; ///< with ghosts; empty: undeformed
    std::vector<dealii::Point<3>>             vertices;     ///< this rank's own vertices
    std::vector<std::array<dealii::types::global_dof_index, 3>> vertex_dofs;
    /// The points keep their place in their cells when the mesh deforms:
    /// located on the reference mesh, evaluated at their reference points.
    const dealii::MappingQ1<3>                reference_mapping;
    /// Where this rank's line-source points lie, and in whose cells; the
    /// electrodes (every rank asks for all of them).
    std::unique_ptr<dealii::Utilities::MPI::RemotePointEvaluation<3>> line_sources, probes;
    /// (vertex dof of this rank, the source point nearest to it)
    std::vector<std::pair<dealii::types::global_dof_index, std::size_t>> nearest_source;
    unsigned                                  iterations = 0;
  };
} // namespace myocem::emg

#endif

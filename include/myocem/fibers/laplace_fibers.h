#ifndef MYOCEM_FIBERS_LAPLACE_FIBERS_H
#define MYOCEM_FIBERS_LAPLACE_FIBERS_H

#include <myocem/fibers/fiber_catalog.h>
#include <myocem/fibers/fiber_set.h>

#include <deal.II/base/point.h>
#include <deal.II/base/tensor.h>
#include <deal.II/base/types.h>

#include <mpi.h>

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <vector>

namespace dealii
{
  template <int dim, int spacedim>
  class Triangulation;
}

namespace myocem::fibers
{
  /**
   * Fibers that follow the shape of a muscle: streamlines of the gradient
   * of a harmonic potential (the approach of lifex-fiber and OpenDiHu).
   *
   *   Δφ = 0 in the body,  φ = 0 on the origin,  φ = 1 on the insertion,
   *   ∂φ/∂n = 0 elsewhere,
   *
   * solved with continuous Q_k elements (default k = 2) on a p4est
   * triangulation of the body over the ranks (muscle and tendon volumes, so
   * that the field is smooth across their interfaces), MappingQ1, by CG
   * with an AMG preconditioner. No rank holds the mesh or φ of the whole
   * body beyond the coarse cells that p4est keeps everywhere. Then:
   *  - seeds: the cross-section of the muscle volumes by the plane through
   *    the mean position of the band 0.45 < φ < 0.55, normal to the mean
   *    ∇φ there, is sampled on a fine lattice (each rank in its cells),
   *    and `n_fibers` seeds start spread along a space-filling curve
   *    through the samples and move by Lloyd iterations to the centroids of
   *    their Voronoi regions (in the samples), so that any count covers the
   *    section evenly; each ends on its nearest sample (inside the muscle).
   *    The ranks place them together, no rank holding the samples or seeds
   *    of the whole section (place_section_seeds()). Rank r keeps the seeds
   *    of its block of their numbers, [n r / P, n (r + 1) / P);
   *  - tracing: from each seed along ±∇φ/|∇φ| by classical Runge–Kutta
   *    steps of arc length ds, until the next point leaves the muscle
   *    volumes (the tendon or the surface); the last node is the point
   *    where it leaves, found by bisection to 1e-4 ds on the inside, and
   *    the node before it is moved so that the last segment is not shorter
   *    than ds / 2. Nodes run from the origin side to the insertion side.
   *    The rank of a seed's block starts its streamline. A rank evaluates
   *    ∇φ in its owned cells and well inside its ghost cells (the owner's
   *    values to the bit). Where a step that starts in a ghost cell needs
   *    a point beyond, the streamline moves to the cell's owner; where one
   *    that starts in an owned cell does, the rank asks for ∇φ there and
   *    the streamline moves to the rank that answered (rounds of
   *    point-to-point messages in which all ranks take part: about one per
   *    passage through another rank's cells that goes farther than a cell
   *    from this rank's, and one per bisection step of an exit through the
   *    surface where the point outside lies in another rank's box around
   *    its owned cells of a coarse cell), each rank keeping the piece it
   *    traced, and the pieces go to the block rank at the end;
   *  - the neuromuscular junction of each fiber where φ along it reaches
   *    0.5 + band (U − 1/2), U uniform from the seed;
   *  - direction(X) = ∇φ/|∇φ| at any point of the body: the material's a0,
   *    from the same field as the fibers.
   * A point on a face between cells takes the values of the cell with the
   * lowest CellId that holds it, and the fibers' nodes and junctions are
   * rounded to 1e-8 cm, so that the seeds and the fibers do not depend on
   * the number of ranks (φ does, by the round-off of the solve).
   */
  class LaplaceFibers
  {
  public:
    struct Parameters
    {
      dealii::types::boundary_id          origin = 0, insertion = 1;
      std::set<dealii::types::material_id> muscle_volumes; ///< material ids with fibers; empty: all
      unsigned                            n_fibers = 100;
      double                              ds       = 0.01; ///< cm
      unsigned                            degree   = 2;
      unsigned                            refinements = 0; ///< of the body's mesh, for φ
      double                              junction_band = 0.1; ///< width in φ
      unsigned                            seed          = 1;
      unsigned                            lloyd_iterations = 50;
      /// The seed section: through section_point with normal section_normal;
      /// a zero normal: automatic (the band around φ = 1/2, see above).
      dealii::Point<3>                    section_point;
      dealii::Tensor<1, 3>                section_normal;
      /// Whether a rank evaluates φ in its ghost cells and a streamline
      /// that leaves them goes on at their owner (the same fibers either
      /// way, in fewer rounds of messages); false: only owned cells answer
      /// and a streamline moves as soon as it needs a point outside them
      /// (the earlier tracing, kept for comparisons).
      bool                                trace_in_ghost_cells = true;
    };

    /// How evenly the seeds cover the cross-section.
    struct Coverage
    {
      double area            = 0; ///< of the muscle's cross-section, cm^2
      double mean_spacing    = 0; ///< sqrt(area / n_fibers), cm
      double covering_radius = 0; ///< largest distance of a point of the section to its nearest seed, cm
      double area_variation  = 0; ///< coefficient of variation of the seeds' Voronoi areas
      std::size_t samples    = 0; ///< lattice points of the section
      std::size_t tracing_rounds = 0; ///< of messages while the fibers were traced
      std::size_t tracing_moves  = 0; ///< of streamlines from one rank to another, all ranks together
      dealii::Point<3>     plane_point;
      dealii::Tensor<1, 3> plane_normal;
    };

    /// What lies at a point, and φ and ∇φ there (in the body).
    struct Value
    {
      enum Where : unsigned char
      {
        outside = 1, ///< of the body
        body    = 2, ///< in the body, not in a muscle volume
        muscle  = 3
      };
      unsigned char        where = outside;
      double               phi   = 0;
      dealii::Tensor<1, 3> gradient;
    };

    /// A fiber traced from seed @p seed.
    struct Traced
    {
      std::size_t seed;
      Fiber       fiber;
    };

    /// Builds the body's mesh on a triangulation (its coarse cells, which
    /// p4est needs on every rank, and their refinements).
    using MeshMaker = std::function<void(dealii::Triangulation<3, 3> &)>;

    /// Collective over @p comm: the mesh of @p make_mesh on a p4est
    /// triangulation over @p comm, refined `refinements` times, and φ on it;
    /// throws InputError if the mesh lacks the origin or insertion surface or
    /// a muscle volume.
    LaplaceFibers(const MeshMaker &make_mesh, const Parameters &p, MPI_Comm comm = MPI_COMM_SELF);
    ~LaplaceFibers();

    /// Collective: the values at @p points (any points, each rank its own).
    std::vector<Value> values(const std::vector<dealii::Point<3>> &points) const;
    /// Collective: ∇φ/|∇φ| at @p points; RunError on every rank if one of
    /// them lies outside the body.
    std::vector<dealii::Tensor<1, 3>> directions(const std::vector<dealii::Point<3>> &points) const;
    /// φ and ∇φ/|∇φ| at @p X (reference coordinates) and whether it lies in
    /// a muscle volume, from this rank's cells alone: RunError outside the
    /// body or where another rank's cells would have to answer (on one
    /// rank: never).
    double               potential(const dealii::Point<3> &X) const;
    dealii::Tensor<1, 3> direction(const dealii::Point<3> &X) const;
    bool                 in_muscle(const dealii::Point<3> &X) const;

    /// Collective: places the seeds; returns this rank's block of them.
    const std::vector<dealii::Point<3>> &place_seeds();
    /// Collective: places the seeds (unless place_seeds() did) and traces
    /// the fibers of this rank's block of them, in seed order; a seed at
    /// the very surface, whose fiber has no length, gives none.
    std::vector<Traced> trace_block();
    /// Collective: the fibers of all seeds, on every rank (for small
    /// meshes and tests; a study keeps them in a LaplaceFiberCatalog).
    std::vector<Fiber> trace();
    const Coverage &coverage() const { return cover; }
    /// This rank's block of the seeds of the last place_seeds(): seeds
    /// first_seed() to first_seed() + seeds().size() − 1 of n_seeds().
    const std::vector<dealii::Point<3>> &seeds() const { return seed_points; }
    std::size_t                          first_seed() const { return seed_offset; }
    std::size_t                          n_seeds() const { return parameters.n_fibers; }
    MPI_Comm                             communicator() const;

  private:
    struct Field;
    struct Tracer;
    std::unique_ptr<Field>        field;
    Parameters                    parameters;
    Coverage                      cover;
    std::vector<dealii::Point<3>> seed_points;
    std::size_t                   seed_offset = 0;

    bool is_muscle(dealii::types::material_id id) const
    {
      return parameters.muscle_volumes.empty() || parameters.muscle_volumes.count(id) > 0;
    }
    /// values(), and the rank that gave each value (n_ranks: none, the
    /// point lies outside the body).
    std::vector<Value> values(const std::vector<dealii::Point<3>> &points, std::vector<unsigned> &answered_by) const;
    /// The plane of the seeds (given or from the band around φ = 1/2).
    void find_section_plane();
    /// Lattice samples (i h, j h) of the section in this rank's muscle cells.
    std::vector<std::array<double, 2>> sample_section(double h) const;
    /// Follows @p t's streamline as far as this rank's cells and the
    /// answers it holds allow; throws Field's Pending where it needs
    /// another rank.
    void advance(Tracer &t) const;
  };

  /**
   * The fibers of a Laplace potential (RemadeFiberCatalog): the ranks trace
   * the blocks of the seeds once, the key of a fiber is its seed. Each rank
   * keeps the nodes of its block of the fibers' numbering and, after
   * localize(), of the fibers it knows (those near its cells and those it
   * owns), sent by their block ranks: the fibers of the whole muscle are on
   * no rank. The same fibers, numbers and pieces as a ListFiberCatalog of
   * LaplaceFibers::trace(), with @p type for every fiber.
   */
  class LaplaceFiberCatalog : public RemadeFiberCatalog
  {
  public:
    /// Collective over @p comm, the communicator of @p laplace.
    LaplaceFiberCatalog(const std::shared_ptr<LaplaceFibers> &laplace, unsigned type, MPI_Comm comm);
    void localize(const std::vector<dealii::BoundingBox<3>> &regions, const std::vector<std::size_t> &fibers,
                  MPI_Comm comm) const override;

  private:
    Fiber        remake(std::size_t f) const override;
    const Fiber *kept_fiber(std::size_t f) const override;
    std::size_t  own_bytes() const override;
    /// Brings the nodes of the fibers this rank knows and does not keep
    /// from their block ranks, and drops those it no longer knows.
    void fetch_known(MPI_Comm comm) const;

    unsigned                             type;
    mutable std::map<std::size_t, Fiber> kept; ///< by fiber number
  };
} // namespace myocem::fibers

#endif

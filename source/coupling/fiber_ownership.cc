#include <myocem/coupling/fiber_ownership.h>

#include <deal.II/base/geometry_info.h>
#include <deal.II/base/mpi.h>
#include <deal.II/boost_adaptors/bounding_box.h>
#include <deal.II/boost_adaptors/point.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/grid/grid_tools_cache.h>

#include <deal.II/numerics/rtree.h>

#include <boost/geometry/index/rtree.hpp>

#include <memory>

#include <algorithm>
#include <limits>
#include <numeric>

namespace myocem::coupling
{
  namespace
  {
    /// Finds points in the locally owned cells of a mesh (reference configuration).
    class OwnedCellLocator
    {
    public:
      explicit OwnedCellLocator(const dealii::parallel::distributed::Triangulation<3> &mesh)
        : cache(mesh, mapping)
      {}

      bool contains(const dealii::Point<3> &p) const
      {
        namespace bgi = boost::geometry::index;
        const auto &tree = cache.get_locally_owned_cell_bounding_boxes_rtree();
        for (auto it = tree.qbegin(bgi::intersects(p)); it != tree.qend(); ++it)
          {
            const auto &cell = it->second;
            try
              {
                const auto unit = mapping.transform_real_to_unit_cell(cell, p);
                if (dealii::GeometryInfo<3>::is_inside_unit_cell(unit, 1e-10))
                  return true;
              }
            catch (const typename dealii::Mapping<3>::ExcTransformationFailed &)
              {
              }
          }
        return false;
      }

    private:
      dealii::MappingQ1<3>    mapping;
      dealii::GridTools::Cache<3> cache;
    };
  } // namespace

  std::function<double(const dealii::Triangulation<3>::cell_iterator &)>
  fiber_node_work(const std::vector<fibers::Fiber> &all, const double work_per_node)
  {
    std::vector<dealii::Point<3>> nodes;
    for (const auto &f : all)
      for (const auto &x : f.nodes)
        nodes.emplace_back(x[0], x[1], x[2]);
    const auto tree = std::make_shared<decltype(dealii::pack_rtree(nodes))>(dealii::pack_rtree(nodes));
    return [tree, work_per_node](const dealii::Triangulation<3>::cell_iterator &cell) {
      namespace bgi = boost::geometry::index;
      std::size_t n = 0;
      for (auto it = tree->qbegin(bgi::intersects(cell->bounding_box())); it != tree->qend(); ++it)
        n += cell->point_inside(*it);
      return work_per_node * double(n);
    };
  }

  std::vector<unsigned> fiber_owners_by_subdomain(const std::vector<fibers::Fiber>                      &all,
                                                  const dealii::parallel::distributed::Triangulation<3> &mesh,
                                                  const MPI_Comm                                         comm)
  {
    const unsigned         rank = dealii::Utilities::MPI::this_mpi_process(comm);
    const unsigned         none = std::numeric_limits<unsigned>::max();
    const OwnedCellLocator locator(mesh);
    std::vector<unsigned>  claim(all.size(), none);
    for (std::size_t f = 0; f < all.size(); ++f)
      {
        const auto &x = all[f].nodes[all[f].nodes.size() / 2];
        if (locator.contains(dealii::Point<3>(x[0], x[1], x[2])))
          claim[f] = rank;
      }
    // One number per fiber, once at setup.
    MPI_Allreduce(MPI_IN_PLACE, claim.data(), int(claim.size()), MPI_UNSIGNED, MPI_MIN, comm);
    const unsigned n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
    const auto     blocks  = fibers::fiber_owners_in_blocks(all.size(), n_ranks);
    for (std::size_t f = 0; f < all.size(); ++f)
      if (claim[f] == none)
        claim[f] = blocks[f];
    // Balanced: the fibers in the order of their claims (each rank's in
    // their global order), dealt out in blocks of equal node counts. Where
    // the subdomains hold equal shares every fiber stays with its claim; a
    // rank whose subdomain holds more passes its last fibers on to the next.
    std::vector<std::size_t> order(all.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return claim[a] < claim[b]; });
    double total = 0;
    for (const auto &f : all)
      total += f.nodes.size();
    std::vector<unsigned> owner(all.size());
    double                before = 0;
    for (const auto f : order)
      {
        const double middle = before + 0.5 * all[f].nodes.size();
        owner[f]            = std::min(n_ranks - 1, unsigned(middle / std::max(total, 1.0) * n_ranks));
        before += all[f].nodes.size();
      }
    return owner;
  }
} // namespace myocem::coupling

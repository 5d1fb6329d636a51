#include <myocem/coupling/fiber_ownership.h>

#include <deal.II/base/geometry_info.h>
#include <myocem/base/memory_bytes.h>

#include <deal.II/base/mpi.h>
#include <deal.II/boost_adaptors/bounding_box.h>
#include <deal.II/boost_adaptors/point.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/grid/grid_tools_cache.h>

#include <deal.II/numerics/rtree.h>

#include <boost/geometry/index/rtree.hpp>

#include <memory>

#include <algorithm>
#include <set>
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
  std::function<double(const dealii::Triangulation<3>::cell_iterator &)>
  fiber_node_work(std::shared_ptr<const fibers::FiberCatalog> catalog, const double work_per_node)
  {
    return [catalog, work_per_node](const dealii::Triangulation<3>::cell_iterator &cell) {
      // Pieces do not share nodes, and every node in the cell's box is in
      // one of the pieces that meet it.
      std::size_t n = 0;
      for (const auto &piece : catalog->pieces(cell->bounding_box()))
        for (const auto &x : piece.nodes)
          n += cell->point_inside(dealii::Point<3>(x[0], x[1], x[2]));
      return work_per_node * double(n);
    };
  }

  FiberOwnership::FiberOwnership(const fibers::FiberCatalog &catalog, const FiberDistribution d,
                                 const dealii::parallel::distributed::Triangulation<3> &mesh, const MPI_Comm c)
    : comm(c)
    , n_fibers(catalog.n_fibers())
    , n_ranks(dealii::Utilities::MPI::n_mpi_processes(c))
    , distribution(d)
  {
    const unsigned rank = dealii::Utilities::MPI::this_mpi_process(comm);
    block_first         = n_fibers * rank / n_ranks;
    const std::size_t block_end = n_fibers * (rank + 1) / n_ranks;
    if (distribution == FiberDistribution::blocks)
      {
        for (std::size_t f = block_first; f < block_end; ++f)
          mine.push_back(f);
        return;
      }
    // 1. Claims: the fibers whose middle node lies in one of this rank's
    //    cells, among the fibers that pass through its subdomain's box.
    std::map<unsigned, std::vector<std::size_t>> claims;
    {
      const auto region = fibers::owned_region(mesh, 0); // none if the rank owns no cell
      if (!region.empty())
        {
          const OwnedCellLocator locator(mesh);
          std::set<std::size_t>  claimed;
          for (const auto &piece : catalog.pieces(region[0]))
            {
              const std::size_t middle = catalog.n_nodes(piece.fiber) / 2;
              if (middle >= piece.first && middle < piece.first + piece.nodes.size())
                {
                  const auto &x = piece.nodes[middle - piece.first];
                  if (locator.contains(dealii::Point<3>(x[0], x[1], x[2])))
                    claimed.insert(piece.fiber);
                }
            }
          for (const auto f : claimed)
            claims[block_of(f)].push_back(f);
        }
    }
    // 2. The directory keeps the lowest claim (a node on a subdomain face);
    //    a fiber nobody claims stays with its block rank, the directory.
    const unsigned none = std::numeric_limits<unsigned>::max();
    std::vector<unsigned> claim(block_end - block_first, none);
    for (const auto &[from, fibers] : dealii::Utilities::MPI::some_to_some(comm, claims))
      for (const auto f : fibers)
        claim[f - block_first] = std::min(claim[f - block_first], from);
    std::map<unsigned, std::vector<std::size_t>> granted;
    for (std::size_t f = block_first; f < block_end; ++f)
      granted[claim[f - block_first] == none ? rank : claim[f - block_first]].push_back(f);
    std::vector<std::size_t> my_claims;
    for (const auto &[from, fibers] : dealii::Utilities::MPI::some_to_some(comm, granted))
      my_claims.insert(my_claims.end(), fibers.begin(), fibers.end());
    std::sort(my_claims.begin(), my_claims.end());
    // 3. Balanced: in the order of the claims (rank, then fiber number) the
    //    fibers are dealt out in blocks of equal node counts. The node
    //    counts are whole numbers: the prefix sums are exact.
    unsigned long long local_nodes = 0, before = 0;
    for (const auto f : my_claims)
      local_nodes += catalog.n_nodes(f);
    MPI_Exscan(&local_nodes, &before, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
    if (rank == 0)
      before = 0;
    const double total = std::max(double(catalog.n_nodes()), 1.0);
    std::map<unsigned, std::vector<std::pair<std::size_t, unsigned>>> entries;
    std::map<unsigned, std::vector<std::size_t>>                      given;
    for (const auto f : my_claims)
      {
        const double   middle = double(before) + 0.5 * double(catalog.n_nodes(f));
        const unsigned owner  = std::min(n_ranks - 1, unsigned(middle / total * n_ranks));
        before += catalog.n_nodes(f);
        entries[block_of(f)].emplace_back(f, owner);
        given[owner].push_back(f);
      }
    // 4. The directory learns the owners, the owners their fibers.
    directory.assign(block_end - block_first, none);
    for (const auto &[from, pairs] : dealii::Utilities::MPI::some_to_some(comm, entries))
      for (const auto &[f, owner] : pairs)
        directory[f - block_first] = owner;
    for (const auto &[from, fibers] : dealii::Utilities::MPI::some_to_some(comm, given))
      mine.insert(mine.end(), fibers.begin(), fibers.end());
    std::sort(mine.begin(), mine.end());
  }

  unsigned FiberOwnership::block_of(const std::size_t f) const
  {
    // The inverse of fibers::fiber_owners_in_blocks().
    return fibers::block_rank_of(f, n_fibers, n_ranks);
  }

  std::map<std::size_t, unsigned> FiberOwnership::owners_of(const std::vector<std::size_t> &fibers) const
  {
    std::vector<std::size_t> wanted(fibers);
    std::sort(wanted.begin(), wanted.end());
    wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
    std::map<std::size_t, unsigned> owners;
    if (distribution == FiberDistribution::blocks)
      {
        for (const auto f : wanted)
          owners[f] = block_of(f);
        return owners;
      }
    std::map<unsigned, std::vector<std::size_t>> asked;
    for (const auto f : wanted)
      asked[block_of(f)].push_back(f);
    // The question, then the answer in the question's order.
    std::map<unsigned, std::vector<unsigned>> answers;
    for (const auto &[from, list] : dealii::Utilities::MPI::some_to_some(comm, asked))
      for (const auto f : list)
        answers[from].push_back(directory[f - block_first]);
    for (const auto &[from, list] : dealii::Utilities::MPI::some_to_some(comm, answers))
      for (std::size_t i = 0; i < list.size(); ++i)
        owners[asked.at(from)[i]] = list[i];
    return owners;
  }

  std::size_t FiberOwnership::memory_consumption() const
  {
    return sizeof(*this) + bytes_of(directory) + bytes_of(mine);
  }
} // namespace myocem::coupling

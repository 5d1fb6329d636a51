#include <myocem/base/memory_bytes.h>
#include <myocem/coupling/fiber_to_tissue.h>

#include <deal.II/base/bounding_box.h>
#include <deal.II/numerics/rtree.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>

namespace myocem::coupling
{
  namespace
  {
    dealii::Point<3> point(const fibers::Point &p) { return dealii::Point<3>(p[0], p[1], p[2]); }

    /// Nearest point of fiber segment a-b to x: (distance, parameter t in [0, 1]).
    std::pair<double, double> project(const dealii::Point<3> &x, const dealii::Point<3> &a, const dealii::Point<3> &b)
    {
      const dealii::Tensor<1, 3> ab = b - a;
      const double               t  = std::clamp(((x - a) * ab) / std::max(ab.norm_square(), 1e-300), 0.0, 1.0);
      return {(x - (a + t * ab)).norm(), t};
    }

    /// The node of a fiber nearest to x, coarse to fine: every m-th node
    /// (m ~ sqrt(n)), then the 2m around the best (exact for fibers that do
    /// not fold back within m nodes).
    unsigned nearest_node(const std::vector<fibers::Point> &nodes, const dealii::Point<3> &x)
    {
      const unsigned n = nodes.size(), m = std::max(1u, unsigned(std::sqrt(double(n))));
      unsigned       best = 0;
      double         d2   = std::numeric_limits<double>::max();
      const auto     try_node = [&](const unsigned i) {
        const double d = (x - point(nodes[i])).norm_square();
        if (d < d2)
          {
            d2   = d;
            best = i;
          }
      };
      for (unsigned i = 0; i < n; i += m)
        try_node(i);
      try_node(n - 1);
      const unsigned coarse = best;
      for (unsigned i = coarse > m ? coarse - m : 0; i < std::min(n, coarse + m + 1); ++i)
        try_node(i);
      return best;
    }

    /**
     * Which fibers are nearest to a point, without looking at every fiber:
     * the bounding boxes of runs of consecutive segments of every fiber
     * (reference configuration) in an R-tree, visited nearest box first.
     * A fiber is evaluated (its distance computed) when one of its boxes
     * comes up, and the visit stops when the next box is farther than the
     * k-th nearest fiber found: every fiber not evaluated then lies wholly
     * in boxes beyond it. The result is the one of evaluating every fiber,
     * for any distance that is not below the distance to the fiber's
     * polyline (the box bound is then a lower bound of it); ties go to the
     * lower fiber index.
     */
    class FiberSearch
    {
    public:
      /// Over pieces of fibers: @p owner[p] is the number (among the fibers
      /// searched) of the fiber that piece p belongs to.
      FiberSearch(const std::vector<fibers::FiberPiece> &pieces, const std::vector<unsigned> &owner)
      {
        std::vector<std::pair<dealii::BoundingBox<3>, unsigned>> boxes;
        for (std::size_t p = 0; p < pieces.size(); ++p)
          {
            const auto &nodes = pieces[p].nodes;
            if (nodes.empty())
              continue;
            // Runs of segments_per_box segments overlap by a node, so that
            // every segment lies wholly in one box.
            for (std::size_t first = 0; first == 0 || first + 1 < nodes.size(); first += segments_per_box)
              {
                const std::size_t last = std::min(nodes.size() - 1, first + segments_per_box);
                boxes.emplace_back(fibers::bounding_box_of(nodes, first, last), owner[p]);
              }
          }
        tree = dealii::pack_rtree(boxes);
      }

      /// The fibers evaluated for the @p k nearest, as (evaluate(f), f) in
      /// ascending order of evaluate(f).distance (then f): the first k are
      /// the k nearest (all fibers if there are fewer), and every fiber as
      /// near as the k-th is among them, so that a tie for the k-th place
      /// shows. evaluate(f).distance must not be below the distance from the
      /// point to fiber f's polyline.
      template <typename Evaluate>
      auto nearest(const dealii::Point<3> &x, const unsigned k, const Evaluate &evaluate) const
      {
        using Entry = std::pair<decltype(evaluate(0u)), unsigned>;
        const auto before = [](const Entry &a, const Entry &b) {
          return a.first.distance < b.first.distance || (a.first.distance == b.first.distance && a.second < b.second);
        };
        std::vector<Entry>    found; // evaluated fibers, ascending
        std::vector<unsigned> seen;  // their indices, ascending
        std::vector<std::pair<double, unsigned>> boxes; // (box distance, fiber), ascending
        // The m nearest boxes, m growing until the k-th fiber found is
        // nearer than the farthest box taken (or every box is taken).
        for (std::size_t m = 2 * std::max(k, 1u);; m *= 4)
          {
            found.clear();
            seen.clear();
            boxes.clear();
            for (auto it = tree.qbegin(boost::geometry::index::nearest(x, unsigned(m))); it != tree.qend(); ++it)
              boxes.emplace_back(box_distance(x, it->first), it->second);
            std::sort(boxes.begin(), boxes.end());
            bool complete = boxes.size() < m;
            for (const auto &[bound, f] : boxes)
              {
                // A box farther than the k-th fiber (with a margin for the
                // rounding of the R-tree's comparable distance) ends it.
                if (found.size() >= k && bound > found[k - 1].first.distance * (1 + 1e-9) + 1e-300)
                  {
                    complete = true;
                    break;
                  }
                const auto pos = std::lower_bound(seen.begin(), seen.end(), f);
                if (pos != seen.end() && *pos == f)
                  continue;
                seen.insert(pos, f);
                const Entry entry(evaluate(f), f);
                found.insert(std::upper_bound(found.begin(), found.end(), entry, before), entry);
              }
            if (complete)
              break;
          }
        return found;
      }

    private:
      static constexpr std::size_t segments_per_box = 16;

      static double box_distance(const dealii::Point<3> &x, const dealii::BoundingBox<3> &box)
      {
        double d2 = 0;
        for (unsigned d = 0; d < 3; ++d)
          {
            const double below = box.get_boundary_points().first[d] - x[d],
                         above = x[d] - box.get_boundary_points().second[d];
            const double gap   = std::max({below, above, 0.0});
            d2 += gap * gap;
          }
        return std::sqrt(d2);
      }

      dealii::RTree<std::pair<dealii::BoundingBox<3>, unsigned>> tree;
    };
  } // namespace

  namespace
  {
    /// Pieces grouped by fiber: the fibers' numbers in ascending order,
    /// the pieces of each, and for each piece its fiber's place in that
    /// order.
    struct PieceGroups
    {
      std::vector<std::size_t>              fibers;
      std::vector<std::vector<std::size_t>> pieces;
      std::vector<unsigned>                 owner;

      explicit PieceGroups(const std::vector<fibers::FiberPiece> &all)
      {
        std::vector<std::size_t> order(all.size());
        for (std::size_t p = 0; p < order.size(); ++p)
          order[p] = p;
        std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) {
          return all[a].fiber < all[b].fiber || (all[a].fiber == all[b].fiber && all[a].first < all[b].first);
        });
        owner.resize(all.size());
        for (const auto p : order)
          {
            if (fibers.empty() || fibers.back() != all[p].fiber)
              {
                fibers.push_back(all[p].fiber);
                pieces.emplace_back();
              }
            pieces.back().push_back(p);
            owner[p] = unsigned(fibers.size() - 1);
          }
      }
    };

    std::vector<fibers::FiberPiece> whole_fibers(const std::vector<fibers::Fiber> &fibers)
    {
      std::vector<fibers::FiberPiece> pieces(fibers.size());
      std::size_t                     offset = 0;
      for (std::size_t f = 0; f < fibers.size(); ++f)
        {
          pieces[f].fiber        = f;
          pieces[f].first_global = offset;
          pieces[f].nodes        = fibers[f].nodes;
          offset += fibers[f].nodes.size();
        }
      return pieces;
    }

    std::size_t count_nodes(const std::vector<fibers::Fiber> &fibers)
    {
      std::size_t n = 0;
      for (const auto &f : fibers)
        n += f.nodes.size();
      return n;
    }
  } // namespace

  FiberToTissue::FiberToTissue(const std::vector<fibers::Fiber> &fibers, const std::vector<dealii::Point<3>> &points,
                               const unsigned n_nearest, const double eps_cm, const NearestFiberSearch search)
    : FiberToTissue(whole_fibers(fibers), count_nodes(fibers), points, n_nearest, eps_cm, search)
  {}

  FiberToTissue::FiberToTissue(const std::vector<fibers::FiberPiece> &pieces, const std::size_t n_all_nodes,
                               const std::vector<dealii::Point<3>> &points, const unsigned n_nearest,
                               const double eps_cm, const NearestFiberSearch search)
    : total_nodes(n_all_nodes)
    , geometry_bytes(fibers::piece_bytes(pieces))
  {
    const PieceGroups groups(pieces);
    struct Candidate
    {
      double      distance;
      std::size_t node_a, node_b;
      double      t;
    };
    // The closest point of fiber f (its place in groups) to x: the nearest
    // node of each piece, then the two segments next to it.
    const auto closest = [&](const dealii::Point<3> &x, const unsigned f) {
      Candidate best{std::numeric_limits<double>::max(), 0, 0, 0.0};
      for (const auto p : groups.pieces[f])
        {
          const auto       &node  = pieces[p].nodes;
          const std::size_t first = pieces[p].first_global;
          const unsigned    i     = nearest_node(node, x);
          const double      d_i   = (x - point(node[i])).norm();
          if (d_i < best.distance)
            best = {d_i, first + i, first + i, 0.0};
          for (const unsigned j : {i - 1, i + 1})
            if (j < node.size()) // i - 1 wraps around for i = 0
              {
                const auto [d, t] = project(x, point(node[i]), point(node[j]));
                if (d < best.distance)
                  best = {d, first + i, first + j, t};
              }
        }
      return best;
    };
    // Every fiber looked at, in index order, the k nearest first.
    const auto exhaustive = [&](const dealii::Point<3> &x, std::vector<Candidate> &candidates) {
      for (unsigned f = 0; f < groups.fibers.size(); ++f)
        candidates.push_back(closest(x, f));
      const std::size_t k = std::min<std::size_t>(n_nearest, candidates.size());
      std::partial_sort(candidates.begin(), candidates.begin() + k, candidates.end(),
                        [](const Candidate &a, const Candidate &b) { return a.distance < b.distance; });
      candidates.resize(k);
    };
    const std::unique_ptr<const FiberSearch> boxes =
      search == NearestFiberSearch::boxes ? std::make_unique<const FiberSearch>(pieces, groups.owner) : nullptr;
    std::vector<Candidate> candidates;
    row_start.push_back(0);
    for (const auto &x : points)
      {
        candidates.clear();
        if (boxes)
          {
            const auto found = boxes->nearest(x, n_nearest, [&](const unsigned f) { return closest(x, f); });
            // Fibers that tie for the k-th place (a point midway between
            // fibers of a regular grid) are chosen among as the exhaustive
            // search chooses, which the shipped results were computed with.
            if (n_nearest > 0 && found.size() > n_nearest &&
                found[n_nearest].first.distance == found[n_nearest - 1].first.distance)
              exhaustive(x, candidates);
            else
              for (std::size_t c = 0; c < std::min<std::size_t>(n_nearest, found.size()); ++c)
                candidates.push_back(found[c].first);
          }
        else
          exhaustive(x, candidates);
        const std::size_t k = candidates.size();
        // Fewer fibers than asked for: whether more lie beyond is unknown.
        farthest = k < n_nearest ? std::numeric_limits<double>::infinity() :
                                   std::max(farthest, k > 0 ? candidates[k - 1].distance : 0.0);
        double sum = 0;
        for (std::size_t c = 0; c < k; ++c)
          sum += 1 / (candidates[c].distance * candidates[c].distance + eps_cm * eps_cm);
        for (std::size_t c = 0; c < k; ++c)
          {
            const double w = 1 / (candidates[c].distance * candidates[c].distance + eps_cm * eps_cm) / sum;
            columns.push_back(candidates[c].node_a);
            weights.push_back(w * (1 - candidates[c].t));
            if (candidates[c].t > 0)
              {
                columns.push_back(candidates[c].node_b);
                weights.push_back(w * candidates[c].t);
              }
          }
        row_start.push_back(columns.size());
      }
    renumber_columns();
  }

  std::size_t FiberToTissue::n_points_without_nodes() const
  {
    std::size_t n = 0;
    for (std::size_t p = 0; p + 1 < row_start.size(); ++p)
      n += row_start[p + 1] == row_start[p];
    return n;
  }

  std::vector<std::size_t> FiberToTissue::row_nodes(const std::size_t point) const
  {
    std::vector<std::size_t> out;
    for (std::size_t k = row_start[point]; k < row_start[point + 1]; ++k)
      out.push_back(nodes[columns[k]]);
    return out;
  }

  void FiberToTissue::renumber_columns()
  {
    // Columns (global node numbers) renumbered to the needed nodes alone;
    // the products keep their order.
    nodes = columns;
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    for (auto &c : columns)
      c = std::lower_bound(nodes.begin(), nodes.end(), c) - nodes.begin();
  }

  namespace
  {
    /// @p box grown by @p margin on every side.
    dealii::BoundingBox<3> grown(const dealii::BoundingBox<3> &box, const double margin)
    {
      auto [lo, hi] = box.get_boundary_points();
      for (unsigned d = 0; d < 3; ++d)
        {
          lo[d] -= margin;
          hi[d] += margin;
        }
      return dealii::BoundingBox<3>(std::make_pair(lo, hi));
    }

    bool contains(const dealii::BoundingBox<3> &outer, const dealii::BoundingBox<3> &inner)
    {
      for (unsigned d = 0; d < 3; ++d)
        if (inner.get_boundary_points().first[d] < outer.get_boundary_points().first[d] ||
            inner.get_boundary_points().second[d] > outer.get_boundary_points().second[d])
          return false;
      return true;
    }

  } // namespace

  std::unique_ptr<FiberToTissue> FiberToTissue::from_nearby_pieces(const fibers::FiberCatalog         &catalog,
                                                                   const std::vector<dealii::Point<3>> &points,
                                                                   const unsigned n_nearest, const double eps_cm)
  {
    auto result = std::make_unique<FiberToTissue>(std::vector<fibers::FiberPiece>(), catalog.n_nodes(),
                                                  std::vector<dealii::Point<3>>(), n_nearest, eps_cm);
    if (catalog.n_fibers() == 0)
      {
        result->row_start.assign(points.size() + 1, 0);
        return result;
      }
    // The points in cubes of a few fiber spacings, each cube done on its
    // own with the pieces of the fibers near its points: a subdomain that
    // is not a box (a partition cut on a diagonal, a space-filling curve's
    // piece) takes the fibers near its points, one cube's at a time.
    const double                                            cube = 4 * catalog.spacing();
    std::map<std::array<long, 3>, std::vector<std::size_t>> cubes;
    for (std::size_t p = 0; p < points.size(); ++p)
      {
        std::array<long, 3> key;
        for (unsigned d = 0; d < 3; ++d)
          key[d] = long(std::floor(points[p][d] / cube));
        cubes[key].push_back(p);
      }
    const auto everything = catalog.bounding_box();
    std::vector<std::vector<std::pair<std::size_t, double>>> rows(points.size()); // (global node, weight)
    for (const auto &[key, members] : cubes)
      {
        std::vector<dealii::Point<3>> mine;
        for (const auto p : members)
          mine.push_back(points[p]);
        const dealii::BoundingBox<3> box(mine);
        // Every fiber point within distance h of a point lies in the box
        // grown by h, and so in a piece: once the k-th nearest fiber of
        // every point is within h, its row is that of all fibers.
        for (double h = catalog.spacing();; h *= 2)
          {
            const auto          around = grown(box, h);
            const FiberToTissue part(catalog.pieces(around), catalog.n_nodes(), mine, n_nearest, eps_cm);
            if (!contains(around, everything) && part.farthest > h)
              continue;
            for (std::size_t i = 0; i < members.size(); ++i)
              for (std::size_t j = part.row_start[i]; j < part.row_start[i + 1]; ++j)
                rows[members[i]].emplace_back(part.nodes[part.columns[j]], part.weights[j]);
            result->farthest       = std::max(result->farthest, part.farthest);
            result->geometry_bytes = std::max(result->geometry_bytes, part.geometry_bytes);
            break;
          }
      }
    result->set_rows(rows);
    return result;
  }

  std::unique_ptr<FiberToTissue>
  FiberToTissue::from_rows(const std::vector<std::vector<std::pair<std::size_t, double>>> &rows,
                           const std::size_t n_all_nodes, const std::size_t setup_geometry_bytes)
  {
    auto result = std::make_unique<FiberToTissue>(std::vector<fibers::FiberPiece>(), n_all_nodes,
                                                  std::vector<dealii::Point<3>>());
    result->set_rows(rows);
    result->geometry_bytes = setup_geometry_bytes;
    return result;
  }

  void FiberToTissue::set_rows(const std::vector<std::vector<std::pair<std::size_t, double>>> &rows)
  {
    // The rows in the points' order.
    row_start.assign(1, 0);
    columns.clear();
    weights.clear();
    for (const auto &row : rows)
      {
        for (const auto &[node, weight] : row)
          {
            columns.push_back(node);
            weights.push_back(weight);
          }
        row_start.push_back(columns.size());
      }
    renumber_columns();
  }

  void FiberToTissue::apply_to_all_nodes(const std::vector<double> &node_values,
                                         std::vector<double>       &point_values) const
  {
    std::vector<double> needed(nodes.size());
    for (std::size_t k = 0; k < nodes.size(); ++k)
      needed[k] = node_values[nodes[k]];
    apply(needed, point_values);
  }

  std::size_t FiberToTissue::memory_consumption() const
  {
    return sizeof(*this) + bytes_of(row_start) + bytes_of(columns) + bytes_of(nodes) + bytes_of(weights);
  }

  void FiberToTissue::apply(const std::vector<double> &node_values, std::vector<double> &point_values) const
  {
    point_values.assign(n_points(), 0.0);
    for (std::size_t p = 0; p + 1 < row_start.size(); ++p)
      {
        double sum = 0;
        for (std::size_t k = row_start[p]; k < row_start[p + 1]; ++k)
          sum += weights[k] * node_values[columns[k]];
        point_values[p] = sum;
      }
  }

  std::function<dealii::Tensor<1, 3>(const dealii::Point<3> &)>
  nearest_fiber_direction(const std::vector<fibers::Fiber> &fibers)
  {
    return nearest_fiber_direction(std::make_shared<const fibers::ListFiberCatalog>(fibers));
  }

  std::function<dealii::Tensor<1, 3>(const dealii::Point<3> &)>
  nearest_fiber_direction(std::shared_ptr<const fibers::FiberCatalog> catalog,
                          std::shared_ptr<std::size_t>                peak_bytes)
  {
    struct Segment
    {
      double               distance;
      dealii::Tensor<1, 3> direction;
    };
    /// The pieces of the fibers near one cube of space, and their search.
    struct Tile
    {
      double                          margin   = 0;
      bool                            whole    = false; ///< every fiber whole
      bool                            complete = true;  ///< built from every fiber near it
      std::size_t                     last_use = 0;
      std::vector<fibers::FiberPiece> pieces;
      std::unique_ptr<PieceGroups>    groups;
      std::unique_ptr<FiberSearch>    search;
    };
    struct Tiles
    {
      std::map<std::array<long, 3>, Tile> tiles;
      std::size_t                         uses = 0;
    };
    const auto   cache = std::make_shared<Tiles>();
    const double size  = 4 * catalog->spacing(); // cm, a tile's edge
    const auto   build = [catalog, size](const std::array<long, 3> &key, const double margin, Tile &tile) {
      dealii::Point<3> lo, hi;
      for (unsigned d = 0; d < 3; ++d)
        {
          lo[d] = key[d] * size - margin;
          hi[d] = (key[d] + 1) * size + margin;
        }
      const dealii::BoundingBox<3> around(std::make_pair(lo, hi));
      tile.margin = margin;
      tile.whole  = contains(around, catalog->bounding_box());
      tile.pieces   = catalog->pieces(around);
      tile.complete = !catalog->beyond_regions();
      tile.groups   = std::make_unique<PieceGroups>(tile.pieces);
      tile.search = std::make_unique<FiberSearch>(tile.pieces, tile.groups->owner);
    };
    // The segment of fiber f (its place in the tile) nearest to x.
    const auto nearest_segment = [](const Tile &tile, const unsigned f, const dealii::Point<3> &x) {
      double               best = std::numeric_limits<double>::max();
      dealii::Tensor<1, 3> direction({1.0, 0.0, 0.0});
      for (const auto p : tile.groups->pieces[f])
        {
          const auto    &nodes = tile.pieces[p].nodes;
          const unsigned i     = nearest_node(nodes, x);
          for (const unsigned j : {i - 1, i + 1})
            if (j < nodes.size())
              {
                const auto [d, t] = project(x, point(nodes[i]), point(nodes[j]));
                if (d < best)
                  {
                    best      = d;
                    direction = point(nodes[std::max(i, j)]) - point(nodes[std::min(i, j)]);
                  }
              }
        }
      return Segment{best, direction};
    };
    const auto count = [cache, peak_bytes]() {
      if (!peak_bytes)
        return;
      std::size_t bytes = 0;
      for (const auto &[key, tile] : cache->tiles)
        bytes += fibers::piece_bytes(tile.pieces);
      *peak_bytes = std::max(*peak_bytes, bytes);
    };
    return [catalog, cache, size, build, nearest_segment, count](const dealii::Point<3> &x) {
      std::array<long, 3> key;
      for (unsigned d = 0; d < 3; ++d)
        key[d] = long(std::floor(x[d] / size));
      // The quadrature points come cell after cell, so a few tiles serve
      // many points; the cache keeps the 8 used last.
      if (cache->tiles.size() >= 8 && cache->tiles.count(key) == 0)
        cache->tiles.erase(std::min_element(cache->tiles.begin(), cache->tiles.end(), [](const auto &a, const auto &b) {
          return a.second.last_use < b.second.last_use;
        }));
      Tile &tile    = cache->tiles[key];
      tile.last_use = ++cache->uses;
      // A tile built while a search of this rank went beyond the fibers it
      // knew is built again once it knows more (FiberCatalog::localize()).
      if (!tile.search || (!tile.complete && !catalog->beyond_regions()))
        {
          build(key, size / 4, tile);
          count();
        }
      dealii::Tensor<1, 3> direction({1.0, 0.0, 0.0});
      for (;;)
        {
          // The lowest fiber number among equally near fibers, as the loop
          // over every fiber that this replaces chose.
          const auto nearest =
            tile.search->nearest(x, 1, [&](const unsigned f) { return nearest_segment(tile, f, x); });
          const bool found = !nearest.empty() && nearest[0].first.distance < std::numeric_limits<double>::max();
          // Every fiber point nearer than the margin is in the tile's pieces.
          if (tile.whole || (found && nearest[0].first.distance <= tile.margin))
            {
              if (found)
                direction = nearest[0].first.direction;
              break;
            }
          build(key, 2 * tile.margin, tile);
          count();
        }
      return direction / direction.norm();
    };
  }
} // namespace myocem::coupling

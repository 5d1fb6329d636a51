#include <myocem/base/memory_bytes.h>
#include <myocem/coupling/fiber_to_tissue.h>

#include <deal.II/base/bounding_box.h>
#include <deal.II/numerics/rtree.h>

#include <algorithm>
#include <cmath>
#include <limits>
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
      explicit FiberSearch(const std::vector<fibers::Fiber> &fibers)
      {
        std::vector<std::pair<dealii::BoundingBox<3>, unsigned>> boxes;
        for (unsigned f = 0; f < fibers.size(); ++f)
          {
            const auto &nodes = fibers[f].nodes;
            if (nodes.empty())
              continue;
            // Runs of segments_per_box segments overlap by a node, so that
            // every segment lies wholly in one box.
            for (std::size_t first = 0; first == 0 || first + 1 < nodes.size(); first += segments_per_box)
              {
                const std::size_t      last = std::min(nodes.size() - 1, first + segments_per_box);
                dealii::BoundingBox<3> box(std::make_pair(point(nodes[first]), point(nodes[first])));
                for (std::size_t i = first + 1; i <= last; ++i)
                  box.merge_with(dealii::BoundingBox<3>(std::make_pair(point(nodes[i]), point(nodes[i]))));
                boxes.emplace_back(box, f);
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

  FiberToTissue::FiberToTissue(const std::vector<fibers::Fiber> &fibers, const std::vector<dealii::Point<3>> &points,
                               const unsigned n_nearest, const double eps_cm, const NearestFiberSearch search)
  {
    // The nearest node of each fiber, then the two segments next to it,
    // give the closest point of the fiber.
    std::vector<std::size_t> offset;
    for (const auto &f : fibers)
      {
        offset.push_back(total_nodes);
        total_nodes += f.nodes.size();
      }

    struct Candidate
    {
      double      distance;
      std::size_t node_a, node_b;
      double      t;
    };
    // The closest point of fiber f to x.
    const auto closest = [&](const dealii::Point<3> &x, const unsigned f) {
      const auto    &node = fibers[f].nodes;
      const unsigned i    = nearest_node(node, x);
      Candidate      best{(x - point(node[i])).norm(), offset[f] + i, offset[f] + i, 0.0};
      for (const unsigned j : {i - 1, i + 1})
        if (j < node.size()) // i - 1 wraps around for i = 0
          {
            const auto [d, t] = project(x, point(node[i]), point(node[j]));
            if (d < best.distance)
              best = {d, offset[f] + i, offset[f] + j, t};
          }
      return best;
    };
    // Every fiber looked at, in index order, the k nearest first.
    const auto exhaustive = [&](const dealii::Point<3> &x, std::vector<Candidate> &candidates) {
      for (unsigned f = 0; f < fibers.size(); ++f)
        candidates.push_back(closest(x, f));
      const std::size_t k = std::min<std::size_t>(n_nearest, candidates.size());
      std::partial_sort(candidates.begin(), candidates.begin() + k, candidates.end(),
                        [](const Candidate &a, const Candidate &b) { return a.distance < b.distance; });
      candidates.resize(k);
    };
    const std::unique_ptr<const FiberSearch> boxes =
      search == NearestFiberSearch::boxes ? std::make_unique<const FiberSearch>(fibers) : nullptr;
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
    // Columns renumbered to the needed nodes alone; the products keep their order.
    nodes = columns;
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    for (auto &c : columns)
      c = std::lower_bound(nodes.begin(), nodes.end(), c) - nodes.begin();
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
    struct Segment
    {
      double               distance;
      dealii::Tensor<1, 3> direction;
    };
    // The segment of fiber f nearest to x.
    const auto nearest_segment = [](const fibers::Fiber &f, const dealii::Point<3> &x) {
      double               best = std::numeric_limits<double>::max();
      dealii::Tensor<1, 3> direction({1.0, 0.0, 0.0});
      const unsigned       i = nearest_node(f.nodes, x);
      for (const unsigned j : {i - 1, i + 1})
        if (j < f.nodes.size())
          {
            const auto [d, t] = project(x, point(f.nodes[i]), point(f.nodes[j]));
            if (d < best)
              {
                best      = d;
                direction = point(f.nodes[std::max(i, j)]) - point(f.nodes[std::min(i, j)]);
              }
          }
      return Segment{best, direction};
    };
    const auto search = std::make_shared<const FiberSearch>(fibers);
    return [fibers, search, nearest_segment](const dealii::Point<3> &x) {
      dealii::Tensor<1, 3> direction({1.0, 0.0, 0.0});
      // The lowest index among equally near fibers, as the loop over every
      // fiber that this replaces chose.
      const auto nearest = search->nearest(x, 1, [&](const unsigned f) { return nearest_segment(fibers[f], x); });
      if (!nearest.empty() && nearest[0].first.distance < std::numeric_limits<double>::max())
        direction = nearest[0].first.direction;
      return direction / direction.norm();
    };
  }
} // namespace myocem::coupling

#include <myocem/base/memory_bytes.h>
#include <myocem/coupling/fiber_to_tissue.h>

#include <algorithm>
#include <cmath>
#include <limits>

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
  } // namespace

  FiberToTissue::FiberToTissue(const std::vector<fibers::Fiber> &fibers, const std::vector<dealii::Point<3>> &points,
                               const unsigned n_nearest, const double eps_cm)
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
    std::vector<Candidate> candidates;
    row_start.push_back(0);
    for (const auto &x : points)
      {
        candidates.clear();
        for (std::size_t f = 0; f < fibers.size(); ++f)
          {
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
            candidates.push_back(best);
          }
        const std::size_t k = std::min<std::size_t>(n_nearest, candidates.size());
        std::partial_sort(candidates.begin(), candidates.begin() + k, candidates.end(),
                          [](const Candidate &a, const Candidate &b) { return a.distance < b.distance; });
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
    return [fibers](const dealii::Point<3> &x) {
      double               best = std::numeric_limits<double>::max();
      dealii::Tensor<1, 3> direction({1.0, 0.0, 0.0});
      for (const auto &f : fibers)
        {
          const unsigned i = nearest_node(f.nodes, x);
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
        }
      return direction / direction.norm();
    };
  }
} // namespace myocem::coupling

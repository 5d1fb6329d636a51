// The tangent of the segment nearest to a point over every segment of
// every fiber: the brute force that the fiber-direction tests compare with.
#ifndef MYOCEM_TESTS_UNIT_NEAREST_SEGMENT_H
#define MYOCEM_TESTS_UNIT_NEAREST_SEGMENT_H

#include <myocem/fibers/fiber_set.h>

#include <deal.II/base/point.h>
#include <deal.II/base/tensor.h>

#include <algorithm>
#include <limits>
#include <vector>

inline dealii::Tensor<1, 3> nearest_segment_tangent(const std::vector<myocem::fibers::Fiber> &fibers,
                                                    const dealii::Point<3>                  &x)
{
  double               best = std::numeric_limits<double>::max();
  dealii::Tensor<1, 3> tangent;
  for (const auto &f : fibers)
    for (std::size_t j = 0; j + 1 < f.nodes.size(); ++j)
      {
        const dealii::Point<3> a(f.nodes[j][0], f.nodes[j][1], f.nodes[j][2]),
          b(f.nodes[j + 1][0], f.nodes[j + 1][1], f.nodes[j + 1][2]);
        const double t = std::clamp(((x - a) * (b - a)) / (b - a).norm_square(), 0.0, 1.0);
        const double d = (x - (a + t * (b - a))).norm();
        if (d < best)
          {
            best    = d;
            tangent = (b - a) / (b - a).norm();
          }
      }
  return tangent;
}

#endif

#include <myocem/fibers/fiber_set.h>

#include <cmath>

namespace myocem::fibers
{
  std::vector<double> Fiber::arc_lengths() const
  {
    std::vector<double> s(nodes.size(), 0.0);
    for (std::size_t i = 1; i < nodes.size(); ++i)
      {
        const double dx = nodes[i][0] - nodes[i - 1][0], dy = nodes[i][1] - nodes[i - 1][1],
                     dz = nodes[i][2] - nodes[i - 1][2];
        s[i] = s[i - 1] + std::sqrt(dx * dx + dy * dy + dz * dz);
      }
    return s;
  }

  std::vector<Fiber> make_box_fibers(const BoxFibers &box)
  {
    std::vector<Fiber> fibers;
    const double       piece    = box.length / box.n_compartments;
    const unsigned     elements = static_cast<unsigned>(std::ceil(piece / box.ds - 1e-9));
    for (unsigned c = 0; c < box.n_compartments; ++c)
      for (unsigned k = 0; k < box.n_z; ++k)
        for (unsigned j = 0; j < box.n_y; ++j)
          {
            Fiber f;
            const double y = (j + 0.5) * box.width / box.n_y, z = (k + 0.5) * box.height / box.n_z;
            for (unsigned i = 0; i <= elements; ++i)
              f.nodes.push_back({c * piece + piece * i / elements, y, z});
            f.nmj         = box.nmj_fraction * piece;
            f.type        = box.type;
            f.compartment = c;
            fibers.push_back(f);
          }
    return fibers;
  }
} // namespace myocem::fibers

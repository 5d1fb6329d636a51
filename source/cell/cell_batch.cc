#include <myocem/cell/cell_batch.h>

#include <cstdlib>
#include <cstring>
#include <new>

namespace myocem::cell
{
  void AlignedArray::Free::operator()(double *p) const
  {
    std::free(p);
  }

  void AlignedArray::resize(const std::size_t size)
  {
    n = size;
    if (n == 0)
      {
        ptr.reset();
        return;
      }
    const std::size_t bytes = ((n * sizeof(double) + 63) / 64) * 64;
    void             *p     = std::aligned_alloc(64, bytes);
    if (p == nullptr)
      throw std::bad_alloc();
    std::memset(p, 0, bytes);
    ptr.reset(static_cast<double *>(p));
  }

  CellBatch::CellBatch(const std::size_t n_cells, const unsigned n_states, const unsigned n_inputs)
    : n(n_cells)
    , states(n_states)
    , stride(((n_cells + 7) / 8) * 8)
    , y_data(n_states * stride)
    , input_data(n_inputs * stride)
  {}

  void CellBatch::set_all(const std::vector<double> &values)
  {
    for (unsigned k = 0; k < states; ++k)
      for (std::size_t c = 0; c < stride; ++c)
        y_data[k * stride + c] = values[k];
  }
} // namespace myocem::cell

#include <myocem/cell/cell_batch.h>

#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>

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
    , room(n_cells)
    , states(n_states)
    , n_input_arrays(n_inputs)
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

  void CellBatch::set_cell_count(const std::size_t count)
  {
    if (count > room)
      throw std::length_error("CellBatch: " + std::to_string(count) + " cells in a batch for " +
                              std::to_string(room));
    n = count;
  }

  void CellBatch::gather(const CellBatch &from, const unsigned *index, const std::size_t count)
  {
    set_cell_count(count);
    for (unsigned k = 0; k < states; ++k)
      {
        const double *src = from.y() + k * from.ld();
        double       *dst = y() + k * stride;
        for (std::size_t j = 0; j < count; ++j)
          dst[j] = src[index[j]];
      }
    for (unsigned k = 0; k < n_input_arrays; ++k)
      {
        const double *src = from.inputs() + k * from.ld();
        double       *dst = inputs() + k * stride;
        for (std::size_t j = 0; j < count; ++j)
          dst[j] = src[index[j]];
      }
  }

  void CellBatch::move_cell(const std::size_t from, const std::size_t to)
  {
    for (unsigned k = 0; k < states; ++k)
      y_data[k * stride + to] = y_data[k * stride + from];
    for (unsigned k = 0; k < n_input_arrays; ++k)
      input_data[k * stride + to] = input_data[k * stride + from];
  }

  void CellBatch::scatter_states(CellBatch &to, const unsigned *index) const
  {
    for (unsigned k = 0; k < states; ++k)
      {
        const double *src = y() + k * stride;
        double       *dst = to.y() + k * to.ld();
        for (std::size_t j = 0; j < n; ++j)
          dst[index[j]] = src[j];
      }
  }
} // namespace myocem::cell

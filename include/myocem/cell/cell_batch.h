#ifndef MYOCEM_CELL_CELL_BATCH_H
#define MYOCEM_CELL_CELL_BATCH_H

#include <cstddef>
#include <memory>
#include <vector>

namespace myocem::cell
{
  /// Zero-initialized, 64-byte aligned array of doubles (one AVX-512 line).
  class AlignedArray
  {
  public:
    AlignedArray() = default;
    explicit AlignedArray(std::size_t n) { resize(n); }
    void          resize(std::size_t n);
    double       *data() { return ptr.get(); }
    const double *data() const { return ptr.get(); }
    std::size_t   size() const { return n; }
    double       &operator[](std::size_t i) { return ptr[i]; }
    double        operator[](std::size_t i) const { return ptr[i]; }

  private:
    struct Free
    {
      void operator()(double *p) const;
    };
    std::unique_ptr<double[], Free> ptr;
    std::size_t                     n = 0;
  };

  /**
   * States of n cells of one model as structure of arrays: state k of cell c
   * at data()[k * ld() + c], with ld() padded to a multiple of 8 so that each
   * state's array starts on a cache line. The per-cell inputs (stimulus
   * current first) are stored the same way.
   */
  class CellBatch
  {
  public:
    CellBatch(std::size_t n_cells, unsigned n_states, unsigned n_inputs);

    std::size_t n_cells() const { return n; }
    unsigned    n_states() const { return states; }
    std::size_t ld() const { return stride; }

    double       *y() { return y_data.data(); }
    const double *y() const { return y_data.data(); }
    double       *inputs() { return input_data.data(); }
    const double *inputs() const { return input_data.data(); }

    double &state(unsigned k, std::size_t c) { return y_data[k * stride + c]; }
    double  state(unsigned k, std::size_t c) const { return y_data[k * stride + c]; }
    double &input(unsigned k, std::size_t c) { return input_data[k * stride + c]; }

    /// Sets every cell to @p values (one value per state).
    void set_all(const std::vector<double> &values);

    /// Cells this batch has room for (the count it was made with).
    std::size_t capacity() const { return room; }
    /// Uses the first @p count cells only (at most capacity()): a batch of
    /// gathered cells reused without allocating.
    void set_cell_count(std::size_t count);
    /// Copies the states and inputs of cells @p index[0..count) of @p from
    /// into cells 0..count of this batch and uses those.
    void gather(const CellBatch &from, const unsigned *index, std::size_t count);
    /// Copies the states (not the inputs) of cell j of this batch back into
    /// cell index[j] of @p to, for every cell in use.
    void scatter_states(CellBatch &to, const unsigned *index) const;
    /// Copies the states and inputs of cell @p from to cell @p to.
    void move_cell(std::size_t from, std::size_t to);

    /// Bytes of the states and inputs (for the memory count of a run).
    std::size_t memory_consumption() const
    {
      return sizeof(*this) + sizeof(double) * (y_data.size() + input_data.size());
    }

  private:
    std::size_t  n;
    std::size_t  room;
    unsigned     states;
    unsigned     n_input_arrays;
    std::size_t  stride;
    AlignedArray y_data;
    AlignedArray input_data;
  };
} // namespace myocem::cell

#endif

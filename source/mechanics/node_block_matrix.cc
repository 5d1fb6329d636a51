// A matrix in 3 x 3 blocks of floats or doubles (node_block_matrix.h).
#include <myocem/mechanics/node_block_matrix.h>

#include <deal.II/base/mpi.h>
#include <deal.II/lac/trilinos_index_access.h>

#include <Epetra_CrsMatrix.h>
#include <Epetra_Import.h>
#include <Epetra_Vector.h>

#include <algorithm>
#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#endif
#include <cmath>

namespace myocem::mechanics
{
  template <typename Number>
  NodeBlockMatrix<Number>::NodeBlockMatrix() = default;
  template <typename Number>
  NodeBlockMatrix<Number>::~NodeBlockMatrix() = default;

  namespace
  {
    /// The rank's own row of A's local column @p c (-1: a ghost column).
    int own_row_of_column(const Epetra_CrsMatrix &E, const int c)
    {
      return E.RowMap().LID(TrilinosWrappers::types::int_type(TrilinosWrappers::global_index(E.ColMap(), c)));
    }
  } // namespace

  template <typename Number>
  bool NodeBlockMatrix<Number>::initialize(const TrilinosWrappers::SparseMatrix &A, const MPI_Comm comm)
  {
    const Epetra_CrsMatrix &E      = A.trilinos_matrix();
    const int               n_mine = E.NumMyRows();
    bool                    whole  = n_mine % 3 == 0;
    for (int r = 0; whole && r < n_mine; r += 3)
      {
        const auto g = TrilinosWrappers::global_index(E.RowMap(), r);
        whole        = g % 3 == 0 && TrilinosWrappers::global_index(E.RowMap(), r + 1) == g + 1 &&
                TrilinosWrappers::global_index(E.RowMap(), r + 2) == g + 2;
      }
    if (Utilities::MPI::min(whole ? 1 : 0, comm) == 0)
      {
        source = nullptr;
        return false;
      }
    source    = &A;
    n_rows    = A.m();
    n_columns = A.n();
    // Node columns: a column of the rank's own rows gets the node of its
    // block row (so that the mirror of a block is found by its column), a
    // ghost column a node after those, in the order of the global numbers.
    const unsigned             n_block_rows    = unsigned(n_mine / 3);
    const int                  n_local_columns = E.NumMyCols();
    std::vector<unsigned>      node_of(n_local_columns);
    std::vector<unsigned char> component_of(n_local_columns);
    {
      std::vector<int>       own_row(n_local_columns);
      std::vector<long long> ghost_nodes;
      for (int c = 0; c < n_local_columns; ++c)
        if ((own_row[c] = own_row_of_column(E, c)) < 0)
          ghost_nodes.push_back(TrilinosWrappers::global_index(E.ColMap(), c) / 3);
      std::sort(ghost_nodes.begin(), ghost_nodes.end());
      ghost_nodes.erase(std::unique(ghost_nodes.begin(), ghost_nodes.end()), ghost_nodes.end());
      node_columns.assign(3 * (n_block_rows + ghost_nodes.size()), -1);
      for (int c = 0; c < n_local_columns; ++c)
        {
          const long long g = TrilinosWrappers::global_index(E.ColMap(), c);
          const unsigned  j =
            own_row[c] >= 0 ? unsigned(own_row[c] / 3)
                            : n_block_rows + unsigned(std::lower_bound(ghost_nodes.begin(), ghost_nodes.end(), g / 3) -
                                                      ghost_nodes.begin());
          node_of[c]                  = j;
          component_of[c]             = static_cast<unsigned char>(g % 3);
          node_columns[3 * j + g % 3] = c;
        }
    }
    // Calls f(k, local column, value) for every entry of the rows r + k,
    // k = 0, 1, 2, of a block row.
    const auto for_each_entry = [&E](const int r, const auto &f) {
      for (int k = 0; k < 3; ++k)
        {
          int     n_entries = 0;
          double *v         = nullptr;
          int    *columns   = nullptr;
          E.ExtractMyRowView(r + k, n_entries, v, columns);
          for (int e = 0; e < n_entries; ++e)
            f(k, columns[e], v[e]);
        }
    };
    std::vector<int>      slot(node_columns.size() / 3, -1);
    std::vector<unsigned> row_nodes, lower_nodes;
    double                mirrors = 0;
    // The blocks, when @p mirror those on and above the diagonal among the
    // rank's rows (and the ghost columns'); returns the largest entry and,
    // when @p mirror, the largest difference of an entry below the
    // diagonal from its mirror's.
    const auto store = [&](const bool mirror) {
      mirrored = mirror;
      mirrors  = 0;
      block_row_start.assign(1, 0);
      mirrored_end.clear();
      block_column.clear();
      values.clear();
      block_column.reserve(std::size_t(E.NumMyNonzeros()) / (mirror ? 18 : 9) + n_block_rows + 1);
      values.reserve(numbers_per_block * block_column.capacity() + 3);
      double largest = 0, asymmetry = 0;
      for (unsigned b = 0; b < n_block_rows; ++b)
        {
          // The block row's node columns in ascending order (mirrored: its
          // diagonal block, those of its own rows after it, the ghosts), a
          // slot per node column, so that each gets one block; mirrored, the
          // nodes below the diagonal get the place of their mirror block
          // (j, b) in row j instead, found once per block (-2: none).
          const auto kept = [&](const unsigned j) { return !mirror || j >= b; };
          row_nodes.clear();
          lower_nodes.clear();
          if (mirror)
            {
              row_nodes.push_back(b);
              slot[b] = 0;
            }
          for_each_entry(3 * b, [&](int, const int c, double) {
            const unsigned j = node_of[c];
            if (slot[j] == -1)
              {
                slot[j] = 0;
                (kept(j) ? row_nodes : lower_nodes).push_back(j);
              }
          });
          std::sort(row_nodes.begin(), row_nodes.end());
          const std::size_t first = block_column.size();
          for (const unsigned j : row_nodes)
            {
              slot[j] = int(block_column.size());
              block_column.push_back(j);
            }
          for (const unsigned j : lower_nodes)
            {
              const auto begin = block_column.begin() + block_row_start[j],
                         end   = block_column.begin() + mirrored_end[j];
              const auto at    = std::lower_bound(begin, end, b);
              slot[j]          = at != end && *at == b ? int(at - block_column.begin()) : -2;
            }
          values.resize(numbers_per_block * block_column.size(), Number(0));
          for_each_entry(3 * b, [&](const int k, const int c, const double v) {
            largest          = std::max(largest, std::fabs(v));
            const unsigned j = node_of[c];
            if (kept(j))
              {
                values[numbers_per_block * slot[j] + 3 * component_of[c] + k] = Number(v);
                return;
              }
            // Below the diagonal: the mirror is entry (component, k) of
            // block (j, b), stored with row j (0 if it has none).
            const Number mirror_value =
              slot[j] >= 0 ? values[numbers_per_block * slot[j] + 3 * k + component_of[c]] : Number(0);
            asymmetry = std::max(asymmetry, double(std::fabs(Number(v) - mirror_value)));
          });
          for (const unsigned j : row_nodes)
            slot[j] = -1;
          for (const unsigned j : lower_nodes)
            slot[j] = -1;
          const auto own_nodes = std::lower_bound(row_nodes.begin(), row_nodes.end(), n_block_rows) - row_nodes.begin();
          mirrored_end.push_back(unsigned(mirror ? first + own_nodes : first));
          if (mirror)
            mirrors += double(own_nodes - 1);
          block_row_start.push_back(unsigned(block_column.size()));
        }
      values.resize(values.size() + 3, Number(0)); // the last column's fourth lane
      return std::make_pair(Utilities::MPI::max(largest, comm), Utilities::MPI::max(asymmetry, comm));
    };
    // Mirrored if every entry below the diagonal is its mirror's to 1e-6
    // of the largest entry in floats (the floats of a symmetric matrix
    // differ by their rounding at most, 6e-8 of an entry), to 1e-12 in
    // doubles (a rounding of the sums that assembled it); otherwise stored
    // whole.
    const double tolerance          = sizeof(Number) == sizeof(float) ? 1e-6 : 1e-12;
    const auto [largest, asymmetry] = store(true);
    if (asymmetry > tolerance * largest)
      store(false);
    const double stored = Utilities::MPI::sum(9.0 * (double(block_column.size()) + mirrors), comm);
    const double own    = Utilities::MPI::sum(double(E.NumMyNonzeros()), comm);
    fill                = own > 0 ? stored / own : 1.0;
    bytes = Utilities::MPI::sum(double(sizeof(Number) * values.size() + sizeof(unsigned) * block_column.size()), comm);
    ghosted = std::make_unique<Epetra_Vector>(E.ColMap());
    node_src.assign(node_columns.size(), 0.0);
    node_dst.resize_fast(4 * std::size_t(n_block_rows));
    return true;
  }

  template <typename Number>
  template <typename Other>
  void NodeBlockMatrix<Number>::initialize(const NodeBlockMatrix<Other> &other, const MPI_Comm comm)
  {
    source          = other.source;
    n_rows          = other.n_rows;
    n_columns       = other.n_columns;
    fill            = other.fill;
    mirrored        = other.mirrored;
    block_row_start = other.block_row_start;
    mirrored_end    = other.mirrored_end;
    block_column    = other.block_column;
    node_columns    = other.node_columns;
    values.assign(other.values.begin(), other.values.end()); // rounded to Number
    bytes   = Utilities::MPI::sum(double(sizeof(Number) * values.size() + sizeof(unsigned) * block_column.size()), comm);
    ghosted = std::make_unique<Epetra_Vector>(source->trilinos_matrix().ColMap());
    node_src.assign(node_columns.size(), 0.0);
    node_dst.resize_fast(other.node_dst.size());
  }

  namespace
  {
#if defined(__AVX2__) && defined(__FMA__)
    /// A block's three columns as vectors of four doubles; the fourth lane
    /// of each is the next column's first entry (or padding).
    struct BlockColumns
    {
      __m256d c0, c1, c2;
      explicit BlockColumns(const float *a)
        : c0(_mm256_cvtps_pd(_mm_loadu_ps(a)))
        , c1(_mm256_cvtps_pd(_mm_loadu_ps(a + 3)))
        , c2(_mm256_cvtps_pd(_mm_loadu_ps(a + 6)))
      {}
      explicit BlockColumns(const double *a)
        : c0(_mm256_loadu_pd(a))
        , c1(_mm256_loadu_pd(a + 3))
        , c2(_mm256_loadu_pd(a + 6))
      {}
      /// A x in lanes 0-2 (lane 3 a sum of stray entries).
      __m256d times(const double *x) const
      {
        return _mm256_fmadd_pd(c2, _mm256_broadcast_sd(x + 2),
                               _mm256_fmadd_pd(c1, _mm256_broadcast_sd(x + 1),
                                               _mm256_mul_pd(c0, _mm256_broadcast_sd(x))));
      }
      /// A^T x in lanes 0-2 and a zero in lane 3, for x4 = (x0, x1, x2, 0):
      /// the columns dotted with x4, summed across their lanes.
      __m256d transpose_times(const __m256d x4) const
      {
        const __m256d t0 = _mm256_mul_pd(c0, x4), t1 = _mm256_mul_pd(c1, x4), t2 = _mm256_mul_pd(c2, x4);
        const __m256d h01 = _mm256_hadd_pd(t0, t1);                   // t0 01, t1 01, t0 23, t1 23
        const __m256d h2  = _mm256_hadd_pd(t2, _mm256_setzero_pd()); // t2 01, 0, t2 23, 0
        return _mm256_add_pd(_mm256_permute2f128_pd(h01, h2, 0x20), _mm256_permute2f128_pd(h01, h2, 0x31));
      }
    };
#endif
  } // namespace

  template <typename Number>
  void NodeBlockMatrix<Number>::vmult(Vector &dst, const Vector &src) const
  {
    const Epetra_CrsMatrix &E = source->trilinos_matrix();
    const double           *x = src.trilinos_vector()[0];
    if (const Epetra_Import *importer = E.Importer())
      {
        ghosted->Import(src.trilinos_vector(), *importer, Insert);
        x = ghosted->Values();
      }
    for (std::size_t i = 0; i < node_columns.size(); ++i)
      node_src[i] = node_columns[i] >= 0 ? x[node_columns[i]] : 0.0;
    const double *xs           = node_src.data();
    const Number *block        = values.data();
    const auto    n_block_rows = block_row_start.size() - 1;
#if defined(__AVX2__) && defined(__FMA__)
    // The rows' sums, four doubles per node (the fourth a zero), so that a
    // mirrored block adds one aligned vector to the rows of its node, not
    // overlapping the next node's (which would defeat the processor's
    // forwarding of the store to the next load).
    double *y4 = node_dst.data();
    std::fill(node_dst.begin(), node_dst.end(), 0.0);
    for (std::size_t b = 0; b < n_block_rows; ++b)
      {
        const double *xb = xs + 3 * b;
        unsigned      k  = block_row_start[b];
        // Two sums, alternating, so that the additions of consecutive
        // blocks do not wait for each other.
        __m256d sum[2] = {_mm256_setzero_pd(), _mm256_setzero_pd()};
        if (mirrored)
          {
            // The diagonal block, then those above it and their mirrors:
            // row j of the rank gets A^T x_b.
            sum[0]           = BlockColumns(block + numbers_per_block * std::size_t(k)).times(xb);
            const __m256d x4 = _mm256_set_pd(0.0, xb[2], xb[1], xb[0]);
            for (++k; k < mirrored_end[b]; ++k)
              {
                const BlockColumns a(block + numbers_per_block * std::size_t(k));
                const std::size_t  j = block_column[k];
                sum[k & 1]           = _mm256_add_pd(sum[k & 1], a.times(xs + 3 * j));
                _mm256_store_pd(y4 + 4 * j, _mm256_add_pd(_mm256_load_pd(y4 + 4 * j), a.transpose_times(x4)));
              }
          }
        for (; k < block_row_start[b + 1]; ++k)
          sum[k & 1] = _mm256_add_pd(sum[k & 1], BlockColumns(block + numbers_per_block * std::size_t(k))
                                                   .times(xs + 3 * std::size_t(block_column[k])));
        _mm256_store_pd(y4 + 4 * b, _mm256_add_pd(_mm256_load_pd(y4 + 4 * b), _mm256_add_pd(sum[0], sum[1])));
      }
    double *y = dst.trilinos_vector()[0];
    for (std::size_t b = 0; b < n_block_rows; ++b)
      for (unsigned r = 0; r < 3; ++r)
        y[3 * b + r] = y4[4 * b + r];
#else
    double *y = dst.trilinos_vector()[0];
    std::fill(y, y + 3 * n_block_rows, 0.0);
    for (std::size_t b = 0; b < n_block_rows; ++b)
      {
        const double *xb = xs + 3 * b;
        unsigned      k  = block_row_start[b];
        double y3[3] = {0, 0, 0};
        // y3 += A x for the block at @p a (nine numbers, column by column).
        const auto add_product = [&y3](const Number *a, const double *xj) {
          for (unsigned r = 0; r < 3; ++r)
            y3[r] += double(a[r]) * xj[0] + double(a[3 + r]) * xj[1] + double(a[6 + r]) * xj[2];
        };
        if (mirrored)
          {
            add_product(block + numbers_per_block * std::size_t(k), xb);
            for (++k; k < mirrored_end[b]; ++k)
              {
                const Number     *a = block + numbers_per_block * std::size_t(k);
                const std::size_t j = 3 * std::size_t(block_column[k]);
                add_product(a, xs + j);
                for (unsigned c = 0; c < 3; ++c)
                  y[j + c] += double(a[3 * c]) * xb[0] + double(a[3 * c + 1]) * xb[1] + double(a[3 * c + 2]) * xb[2];
              }
          }
        for (; k < block_row_start[b + 1]; ++k)
          add_product(block + numbers_per_block * std::size_t(k), xs + 3 * std::size_t(block_column[k]));
        for (unsigned r = 0; r < 3; ++r)
          y[3 * b + r] += y3[r];
      }
#endif
  }
  template class NodeBlockMatrix<float>;
  template class NodeBlockMatrix<double>;
  template void NodeBlockMatrix<float>::initialize(const NodeBlockMatrix<double> &, MPI_Comm);
} // namespace myocem::mechanics

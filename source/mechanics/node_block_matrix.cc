// A level matrix in 3 x 3 float blocks (node_block_matrix.h).
#include <myocem/mechanics/node_block_matrix.h>

#include <deal.II/base/mpi.h>
#include <deal.II/lac/trilinos_index_access.h>

#include <Epetra_CrsMatrix.h>
#include <Epetra_Import.h>
#include <Epetra_Vector.h>

#include <algorithm>

namespace myocem::mechanics
{
  NodeBlockMatrix::NodeBlockMatrix()  = default;
  NodeBlockMatrix::~NodeBlockMatrix() = default;

  bool NodeBlockMatrix::initialize(const TrilinosWrappers::SparseMatrix &A, const MPI_Comm comm)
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
    // Node columns in the order A's local columns first name them.
    const int                 n_local_columns = E.NumMyCols();
    std::vector<unsigned>     node_of(n_local_columns);
    std::vector<unsigned char> component_of(n_local_columns);
    {
      std::vector<std::pair<long long, int>> by_node(n_local_columns);
      for (int c = 0; c < n_local_columns; ++c)
        by_node[c] = {TrilinosWrappers::global_index(E.ColMap(), c) / 3, c};
      std::sort(by_node.begin(), by_node.end(), [](const auto &a, const auto &b) {
        return a.first != b.first ? a.first < b.first : a.second < b.second;
      });
      node_columns.clear();
      long long last = -1;
      for (const auto &[node, c] : by_node)
        {
          if (node != last)
            {
              node_columns.insert(node_columns.end(), {-1, -1, -1});
              last = node;
            }
          const auto component       = TrilinosWrappers::global_index(E.ColMap(), c) % 3;
          const auto j               = node_columns.size() / 3 - 1;
          node_columns[3 * j + component] = c;
          node_of[c]                 = unsigned(j);
          component_of[c]            = static_cast<unsigned char>(component);
        }
    }
    const unsigned        n_nodes = node_columns.size() / 3;
    std::vector<int>      slot(n_nodes, -1);
    block_row_start.assign(1, 0);
    block_column.clear();
    values.clear();
    block_column.reserve(std::size_t(E.NumMyNonzeros()) / 9 + 1);
    values.reserve(floats_per_block * block_column.capacity());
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
    for (int r = 0; r < n_mine; r += 3)
      {
        // The block row's node columns in the order its rows name them
        // (a slot per node column, so that each gets one block).
        const std::size_t first = block_column.size();
        for_each_entry(r, [&](int, const int c, double) {
          const unsigned j = node_of[c];
          if (slot[j] < 0)
            {
              slot[j] = int(block_column.size());
              block_column.push_back(j);
            }
        });
        values.resize(floats_per_block * block_column.size(), 0.0f);
        for_each_entry(r, [&](const int k, const int c, const double v) {
          values[floats_per_block * slot[node_of[c]] + 4 * component_of[c] + k] = float(v);
        });
        for (std::size_t b = first; b < block_column.size(); ++b)
          slot[block_column[b]] = -1;
        block_row_start.push_back(unsigned(block_column.size()));
      }
    const double stored = Utilities::MPI::sum(9.0 * double(block_column.size()), comm);
    const double own    = Utilities::MPI::sum(double(E.NumMyNonzeros()), comm);
    fill                = own > 0 ? stored / own : 1.0;
    ghosted             = std::make_unique<Epetra_Vector>(E.ColMap());
    node_src.assign(node_columns.size(), 0.0);
    return true;
  }

  void NodeBlockMatrix::vmult(Vector &dst, const Vector &src) const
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
    double       *y       = dst.trilinos_vector()[0];
    const double *xs      = node_src.data();
    const float  *block   = values.data();
    const auto    n_block_rows = block_row_start.size() - 1;
    for (std::size_t b = 0; b < n_block_rows; ++b)
      {
        // The block's columns as vectors of four rows (the fourth a zero):
        // a conversion and three multiply-adds of four lanes per block.
        double y4[4] = {0, 0, 0, 0};
        for (unsigned k = block_row_start[b]; k < block_row_start[b + 1]; ++k)
          {
            const float  *a  = block + floats_per_block * std::size_t(k);
            const double *xj = xs + 3 * std::size_t(block_column[k]);
            const double  x0 = xj[0], x1 = xj[1], x2 = xj[2];
#pragma omp simd
            for (unsigned r = 0; r < 4; ++r)
              y4[r] += double(a[r]) * x0 + double(a[4 + r]) * x1 + double(a[8 + r]) * x2;
          }
        y[3 * b]     = y4[0];
        y[3 * b + 1] = y4[1];
        y[3 * b + 2] = y4[2];
      }
  }
} // namespace myocem::mechanics

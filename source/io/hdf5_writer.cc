// io: one step of a PolylineData as parallel HDF5 with its XDMF grid, by
// deal.II's writer (DataOutBase), for runs too large for a VTU per rank.
#include <myocem/io/hdf5_writer.h>

#include <deal.II/base/data_out_base.h>
#include <deal.II/base/mpi.h>

#include <array>
#include <stdexcept>
#include <tuple>

namespace myocem::io
{
  using namespace dealii;

  namespace
  {
    // deal.II numbers the points of a patch lexicographically, VTK around
    // each face: the VTK point of every lexicographic one.
    constexpr std::array<unsigned, 4> quad_vtk_point{{0, 1, 3, 2}};
    constexpr std::array<unsigned, 8> hex_vtk_point{{0, 1, 3, 2, 4, 5, 7, 6}};

    unsigned patch_dimension(const PolylineData &data)
    {
      switch (data.vtk_cell_type)
        {
          case 4: return 1;
          case 9: return 2;
          case 12: return 3;
          default: throw std::invalid_argument("write_hdf5: VTK cell type " + std::to_string(data.vtk_cell_type));
        }
    }

    /// The names of the data rows in order: scalars, vector components, cell fields.
    std::vector<std::string> data_names(const PolylineData &data)
    {
      std::vector<std::string> names;
      for (const auto &f : data.fields)
        names.push_back(f.first);
      for (const auto &f : data.vector_fields)
        names.insert(names.end(), 3, f.first);
      for (const auto &f : data.cell_fields)
        names.push_back(f.first);
      return names;
    }

    std::vector<std::tuple<unsigned, unsigned, std::string, DataComponentInterpretation::DataComponentInterpretation>>
    vector_ranges(const PolylineData &data)
    {
      std::vector<std::tuple<unsigned, unsigned, std::string, DataComponentInterpretation::DataComponentInterpretation>>
               ranges;
      unsigned row = data.fields.size();
      for (const auto &f : data.vector_fields)
        {
          ranges.emplace_back(row, row + 2, f.first, DataComponentInterpretation::component_is_part_of_vector);
          row += 3;
        }
      return ranges;
    }

    /// The data rows of the point @p point of the cell @p cell into column @p column.
    void fill_column(const PolylineData &data, const std::size_t cell, const std::size_t point, Table<2, float> &rows,
                     const unsigned column)
    {
      unsigned row = 0;
      for (const auto &f : data.fields)
        rows(row++, column) = f.second[point];
      for (const auto &f : data.vector_fields)
        for (unsigned c = 0; c < 3; ++c)
          rows(row++, column) = f.second[3 * point + c];
      for (const auto &f : data.cell_fields)
        rows(row++, column) = f.second[cell];
    }

    Point<3> point_of(const PolylineData &data, const std::size_t i)
    {
      return Point<3>(data.points[i][0], data.points[i][1], data.points[i][2]);
    }

    /// Polylines: one 1D patch per line, subdivided at its points, whose
    /// positions are appended to the data (they need not be on a straight line).
    std::vector<DataOutBase::Patch<1, 3>> line_patches(const PolylineData &data)
    {
      std::vector<DataOutBase::Patch<1, 3>> patches;
      const unsigned                        n_rows = data_names(data).size();
      std::size_t                           first  = 0;
      for (std::size_t line = 0; line < data.line_sizes.size(); ++line)
        {
          const std::size_t n = data.line_sizes[line];
          if (n < 2)
            throw std::invalid_argument("write_hdf5: a polyline of fewer than two points");
          DataOutBase::Patch<1, 3> patch;
          patch.reference_cell       = ReferenceCells::Line;
          patch.n_subdivisions       = n - 1;
          patch.vertices[0]          = point_of(data, first);
          patch.vertices[1]          = point_of(data, first + n - 1);
          patch.points_are_available = true;
          patch.patch_index          = patches.size();
          patch.data.reinit(n_rows + 3, n);
          for (std::size_t i = 0; i < n; ++i)
            {
              fill_column(data, line, first + i, patch.data, i);
              for (unsigned c = 0; c < 3; ++c)
                patch.data(n_rows + c, i) = data.points[first + i][c];
            }
          patches.push_back(std::move(patch));
          first += n;
        }
      return patches;
    }

    /// Quads or hexahedra: one undivided patch per cell.
    template <int dim>
    std::vector<DataOutBase::Patch<dim, 3>> cell_patches(const PolylineData &data)
    {
      constexpr unsigned n_points = 1u << dim;
      const auto        &vtk_point = [](const unsigned l) { return dim == 2 ? quad_vtk_point[l] : hex_vtk_point[l]; };
      std::vector<DataOutBase::Patch<dim, 3>> patches;
      const unsigned                          n_rows = data_names(data).size();
      std::size_t                             first  = 0;
      for (std::size_t cell = 0; cell < data.line_sizes.size(); ++cell)
        {
          if (data.line_sizes[cell] != n_points)
            throw std::invalid_argument("write_hdf5: a cell with " + std::to_string(data.line_sizes[cell]) +
                                        " points, " + std::to_string(n_points) + " expected");
          DataOutBase::Patch<dim, 3> patch;
          patch.reference_cell = ReferenceCells::get_hypercube<dim>();
          patch.n_subdivisions = 1;
          patch.patch_index    = patches.size();
          patch.data.reinit(n_rows, n_points);
          for (unsigned l = 0; l < n_points; ++l)
            {
              patch.vertices[l] = point_of(data, first + vtk_point(l));
              fill_column(data, cell, first + vtk_point(l), patch.data, l);
            }
          patches.push_back(std::move(patch));
          first += n_points;
        }
      return patches;
    }

    template <int dim>
    Hdf5StepSize write_patches(const std::vector<DataOutBase::Patch<dim, 3>> &patches, const PolylineData &data,
                               const std::string &path, MPI_Comm comm)
    {
      // No merging of shared vertices: every cell keeps its own points, as
      // in the VTU pieces; the HDF5 layout that XDMF reads.
      DataOutBase::DataOutFilter filter(DataOutBase::DataOutFilterFlags(false, true));
      DataOutBase::write_filtered_data(patches, data_names(data), vector_ranges(data), filter);
      const Hdf5StepSize size{Utilities::MPI::sum<std::uint64_t>(filter.n_nodes(), comm),
                              Utilities::MPI::sum<std::uint64_t>(filter.n_cells(), comm)};
      if (size.cells == 0)
        throw std::invalid_argument("write_hdf5: no rank has anything to write into " + path);
      // deal.II 9.4's writer fails on a rank without patches (a fiber
      // subset that leaves a rank none): the file is written by the ranks
      // that have some, on a communicator of their own.
      MPI_Comm writers = MPI_COMM_NULL;
      MPI_Comm_split(comm, patches.empty() ? MPI_UNDEFINED : 0, Utilities::MPI::this_mpi_process(comm), &writers);
      if (writers != MPI_COMM_NULL)
        {
          DataOutBase::write_hdf5_parallel(patches, filter, path, writers);
          MPI_Comm_free(&writers);
        }
      Utilities::MPI::sum(0, comm); // the file is complete before any rank names it
      return size;
    }
  } // namespace

  Hdf5StepSize write_hdf5(const PolylineData &data, const std::string &path, MPI_Comm comm)
  {
    switch (patch_dimension(data))
      {
        case 1: return write_patches(line_patches(data), data, path, comm);
        case 2: return write_patches(cell_patches<2>(data), data, path, comm);
        default: return write_patches(cell_patches<3>(data), data, path, comm);
      }
  }

  std::string xdmf_grid(const PolylineData &data, const std::string &h5_name, const double time_ms,
                        const Hdf5StepSize size)
  {
    const unsigned dim = patch_dimension(data);
    XDMFEntry      entry(h5_name, h5_name, time_ms, size.nodes, size.cells, dim, 3);
    for (const auto &f : data.fields)
      entry.add_attribute(f.first, 1);
    for (const auto &f : data.vector_fields)
      entry.add_attribute(f.first, 3);
    for (const auto &f : data.cell_fields)
      entry.add_attribute(f.first, 1);
    const ReferenceCell cell = dim == 1 ? ReferenceCells::Line :
                               dim == 2 ? ReferenceCells::Quadrilateral :
                                          ReferenceCells::Hexahedron;
    return entry.get_xdmf_content(3, cell);
  }

  std::string xdmf_file(const std::string &grids)
  {
    return "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n"
           "  <Domain>\n    <Grid Name=\"CellTime\" GridType=\"Collection\" CollectionType=\"Temporal\">\n" +
           grids + "    </Grid>\n  </Domain>\n</Xdmf>\n";
  }
} // namespace myocem::io

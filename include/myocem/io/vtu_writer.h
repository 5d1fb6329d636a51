#ifndef MYOCEM_IO_VTU_WRITER_H
#define MYOCEM_IO_VTU_WRITER_H

#include <mpi.h>

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace myocem::io
{
  /// Cells of one kind with point and cell data, for ParaView: polylines
  /// (fibers) or hexahedra (the 3D body); each cell lists its own points.
  struct PolylineData
  {
    std::vector<std::array<double, 3>> points;
    std::vector<std::size_t>           line_sizes; ///< points per cell, in order
    std::vector<std::pair<std::string, std::vector<double>>> fields; ///< one value per point
    std::vector<std::pair<std::string, std::vector<double>>> vector_fields; ///< three values per point
    std::vector<std::pair<std::string, std::vector<double>>> cell_fields;   ///< one value per cell
    unsigned vtk_cell_type = 4; ///< 4 polyline, 12 hexahedron
  };

  /// How a series is stored: vtu, a piece per rank and step (NAME.pvd);
  /// hdf5, one file per step that all ranks write together (NAME.xdmf).
  enum class SeriesFormat
  {
    vtu,
    hdf5
  };

  /// Declares the entry `Output format` (vtu|hdf5) in the subsection @p prm
  /// is in, for a study whose series are @p series ("body.pvd, fibers.pvd").
  void declare_series_format(dealii::ParameterHandler &prm, const std::string &series);
  /// The value of that entry.
  SeriesFormat parse_series_format(const dealii::ParameterHandler &prm);

  /**
   * A time series for ParaView, in one of two formats:
   * - vtu: every rank writes its piece NAME_STEP.RANK.vtu, rank 0 the
   *   NAME_STEP.pvtu that joins them and NAME.pvd that lists all steps with
   *   their times;
   * - hdf5: all ranks write NAME_STEP.h5 together (parallel HDF5, deal.II's
   *   writer), rank 0 the NAME.xdmf that lists all steps: one file per step
   *   whatever the rank count, for large runs.
   * The list is rewritten atomically after each step, so that an interrupted
   * run leaves a readable series.
   */
  class PolylineSeries
  {
  public:
    PolylineSeries(std::string directory, std::string name, MPI_Comm comm,
                   SeriesFormat format = SeriesFormat::vtu);
    void write(double time_ms, const PolylineData &data);

    /// The (time, file) entries of the .pvd, for a checkpoint; a restart
    /// puts them back and the series goes on from there.
    const std::vector<std::pair<double, std::string>> &entries() const { return steps; }
    void restore_entries(const std::vector<std::pair<double, std::string>> &e) { steps = e; }

  private:
    void write_vtu(const char *stem, double time_ms, const PolylineData &data);
    void write_hdf5(const char *stem, double time_ms, const PolylineData &data);

    std::string                                    directory, name;
    MPI_Comm                                       comm;
    SeriesFormat                                   format;
    std::vector<std::pair<double, std::string>>    steps;
  };
} // namespace myocem::io

#endif

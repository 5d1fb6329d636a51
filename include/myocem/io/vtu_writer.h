#ifndef MYOCEM_IO_VTU_WRITER_H
#define MYOCEM_IO_VTU_WRITER_H

#include <mpi.h>

#include <array>
#include <string>
#include <utility>
#include <vector>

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

  /**
   * A time series of VTU files: every rank writes its piece NAME_STEP.RANK.vtu,
   * rank 0 the NAME_STEP.pvtu that joins them and NAME.pvd that lists all
   * steps with their times (rewritten atomically after each step, so that an
   * interrupted run leaves a readable series).
   */
  class PolylineSeries
  {
  public:
    PolylineSeries(std::string directory, std::string name, MPI_Comm comm);
    void write(double time_ms, const PolylineData &data);

    /// The (time, file) entries of the .pvd, for a checkpoint; a restart
    /// puts them back and the series goes on from there.
    const std::vector<std::pair<double, std::string>> &entries() const { return steps; }
    void restore_entries(const std::vector<std::pair<double, std::string>> &e) { steps = e; }

  private:
    std::string                                    directory, name;
    MPI_Comm                                       comm;
    std::vector<std::pair<double, std::string>>    steps;
  };
} // namespace myocem::io

#endif

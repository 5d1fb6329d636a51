#ifndef MYOCEM_IO_HDF5_WRITER_H
#define MYOCEM_IO_HDF5_WRITER_H

#include <myocem/io/vtu_writer.h>

#include <mpi.h>

#include <cstdint>
#include <string>

namespace myocem::io
{
  /// The global sizes of one HDF5 step, which its XDMF grid names.
  struct Hdf5StepSize
  {
    std::uint64_t nodes = 0, cells = 0;
  };

  /**
   * Writes @p data, this rank's piece, into the one HDF5 file @p path that
   * all ranks of @p comm write together (collective; deal.II's parallel
   * HDF5 writer, DataOutBase::write_hdf5_parallel). Polylines become 1D
   * patches through their points, quads and hexahedra (VTK order) 2D and 3D
   * patches; cell fields are repeated at the points of their cell. Values
   * are stored in single precision, as deal.II's writer does.
   */
  Hdf5StepSize write_hdf5(const PolylineData &data, const std::string &path, MPI_Comm comm);

  /// The XDMF <Grid> of one step of @p data written by write_hdf5 into
  /// @p h5_name (a name relative to the XDMF file), at @p time_ms.
  std::string xdmf_grid(const PolylineData &data, const std::string &h5_name, double time_ms, Hdf5StepSize size);

  /// A whole XDMF time series from its grids, for ParaView's XDMF reader.
  std::string xdmf_file(const std::string &grids);
} // namespace myocem::io

#endif

#include <myocem/base/output_directory.h>
#include <myocem/io/hdf5_writer.h>
#include <myocem/io/vtu_writer.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>

#include <cstdio>
#include <sstream>

namespace myocem::io
{
  void declare_series_format(dealii::ParameterHandler &prm, const std::string &series)
  {
    std::string xdmf = series;
    for (std::size_t at = xdmf.find(".pvd"); at != std::string::npos; at = xdmf.find(".pvd", at))
      xdmf.replace(at, 4, ".xdmf");
    prm.declare_entry("Output format", "vtu", dealii::Patterns::Selection("vtu|hdf5"),
                      "vtu: a piece per rank and output (" + series + "); hdf5: one parallel HDF5 file per output "
                      "that all ranks write together, listed in " + xdmf + " (ParaView: XDMF reader), for large "
                      "runs. HDF5 stores the values in single precision.");
  }

  SeriesFormat parse_series_format(const dealii::ParameterHandler &prm)
  {
    return prm.get("Output format") == "hdf5" ? SeriesFormat::hdf5 : SeriesFormat::vtu;
  }

  PolylineSeries::PolylineSeries(std::string dir, std::string n, MPI_Comm c, const SeriesFormat f)
    : directory(std::move(dir))
    , name(std::move(n))
    , comm(c)
    , format(f)
  {}

  void PolylineSeries::write(const double time_ms, const PolylineData &data)
  {
    char stem[64];
    std::snprintf(stem, sizeof(stem), "%s_%05zu", name.c_str(), steps.size());
    if (format == SeriesFormat::hdf5)
      write_hdf5(stem, time_ms, data);
    else
      write_vtu(stem, time_ms, data);
  }

  void PolylineSeries::write_hdf5(const char *stem, const double time_ms, const PolylineData &data)
  {
    // Each entry keeps the global sizes of its step ("FILE:NODES:CELLS"), so
    // that the XDMF list can be rebuilt after a restart from a checkpoint.
    const std::string  h5   = std::string(stem) + ".h5";
    const Hdf5StepSize size = io::write_hdf5(data, directory + "/" + h5, comm);
    steps.emplace_back(time_ms, h5 + ":" + std::to_string(size.nodes) + ":" + std::to_string(size.cells));
    if (dealii::Utilities::MPI::this_mpi_process(comm) != 0)
      return;
    std::string grids;
    for (const auto &[t, entry] : steps)
      {
        const std::size_t a = entry.find(':'), b = entry.rfind(':');
        grids += xdmf_grid(data, entry.substr(0, a), t,
                           {std::stoull(entry.substr(a + 1, b - a - 1)), std::stoull(entry.substr(b + 1))});
      }
    write_file_atomically(directory + "/" + name + ".xdmf", xdmf_file(grids));
  }

  void PolylineSeries::write_vtu(const char *stem, const double time_ms, const PolylineData &data)
  {
    const unsigned    rank  = dealii::Utilities::MPI::this_mpi_process(comm);
    const unsigned    ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
    std::ostringstream vtu;
    vtu.precision(10);
    vtu << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" "
           "byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\""
        << data.points.size() << "\" NumberOfCells=\"" << data.line_sizes.size() << "\">\n";
    const auto arrays = [&](const auto &fields, const unsigned components) {
      for (const auto &[field, values] : fields)
        {
          vtu << "<DataArray type=\"Float64\" Name=\"" << field << "\" NumberOfComponents=\"" << components
              << "\" format=\"ascii\">\n";
          for (double v : values)
            vtu << v << ' ';
          vtu << "\n</DataArray>\n";
        }
    };
    vtu << "<PointData>\n";
    arrays(data.fields, 1);
    arrays(data.vector_fields, 3);
    vtu << "</PointData>\n<CellData>\n";
    arrays(data.cell_fields, 1);
    vtu << "</CellData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    for (const auto &p : data.points)
      vtu << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
    vtu << "</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
    for (std::size_t i = 0; i < data.points.size(); ++i)
      vtu << i << ' ';
    vtu << "\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
    std::size_t offset = 0;
    for (std::size_t n : data.line_sizes)
      vtu << (offset += n) << ' ';
    vtu << "\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
    for (std::size_t i = 0; i < data.line_sizes.size(); ++i)
      vtu << data.vtk_cell_type << ' ';
    vtu << "\n</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
    const std::string piece = std::string(stem) + "." + std::to_string(rank) + ".vtu";
    write_file_atomically(directory + "/" + piece, vtu.str());
    dealii::Utilities::MPI::sum(0, comm); // every piece is written before the pvtu names it

    if (rank == 0)
      {
        std::ostringstream pvtu;
        pvtu << "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"0.1\" "
                "byte_order=\"LittleEndian\">\n<PUnstructuredGrid GhostLevel=\"0\">\n<PPointData>\n";
        for (const auto &field : data.fields)
          pvtu << "<PDataArray type=\"Float64\" Name=\"" << field.first << "\"/>\n";
        for (const auto &field : data.vector_fields)
          pvtu << "<PDataArray type=\"Float64\" Name=\"" << field.first << "\" NumberOfComponents=\"3\"/>\n";
        pvtu << "</PPointData>\n<PCellData>\n";
        for (const auto &field : data.cell_fields)
          pvtu << "<PDataArray type=\"Float64\" Name=\"" << field.first << "\"/>\n";
        pvtu << "</PCellData>\n<PPoints>\n<PDataArray type=\"Float64\" NumberOfComponents=\"3\"/>\n</PPoints>\n";
        for (unsigned r = 0; r < ranks; ++r)
          pvtu << "<Piece Source=\"" << stem << "." << r << ".vtu\"/>\n";
        pvtu << "</PUnstructuredGrid>\n</VTKFile>\n";
        write_file_atomically(directory + "/" + stem + ".pvtu", pvtu.str());
        steps.emplace_back(time_ms, std::string(stem) + ".pvtu");
        std::ostringstream pvd;
        pvd << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n";
        for (const auto &[t, file] : steps)
          pvd << "<DataSet timestep=\"" << t << "\" group=\"\" part=\"0\" file=\"" << file << "\"/>\n";
        pvd << "</Collection>\n</VTKFile>\n";
        write_file_atomically(directory + "/" + name + ".pvd", pvd.str());
      }
    else
      steps.emplace_back(time_ms, "");
  }
} // namespace myocem::io

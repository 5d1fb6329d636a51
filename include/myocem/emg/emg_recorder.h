#ifndef MYOCEM_EMG_EMG_RECORDER_H
#define MYOCEM_EMG_EMG_RECORDER_H

#include <myocem/base/node_exchange.h>
#include <myocem/emg/electrodes.h>
#include <myocem/emg/volume_conductor.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/io/vtu_writer.h>

#include <mpi.h>

#include <array>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace myocem
{
  class ParameterFile;
  namespace io
  {
    class SummaryWriter;
  }
} // namespace myocem

namespace myocem::emg
{
  /// Where the sources of phi_e come from (doc/emg.md compares them).
  enum class SourceModel
  {
    line_sources, ///< the fibers' transmembrane currents at their nodes
    bidomain      ///< Vm of the nearest fiber node at each mesh vertex, -div(sigma_i grad Vm)
  };

  /**
   * Transmembrane current (uA) of every node of every fiber, the change of
   * the axial current sigma A dVm/ds along the fiber, lumped at the nodes:
   *
   *   I_k = G [(V_k+1 - V_k) / h_k+ - (V_k - V_k-1) / h_k-],
   *
   * with no axial current through the fiber ends, so that the currents of a
   * fiber add up to zero. @p offsets: the first node of each fiber in @p
   * nodes (and one past the last); @p conductance G = sigma_i A in mS cm.
   */
  void transmembrane_currents(const std::vector<std::size_t> &offsets, const std::vector<dealii::Point<3>> &nodes,
                              const std::vector<double> &vm_mV, double conductance, std::vector<double> &current_uA);

  /// A fiber of this rank as the EMG sees it: its number in the muscle and
  /// its nodes (cm) in the conductor's frame.
  struct SourceFiber
  {
    std::size_t                   number = 0;
    std::vector<dealii::Point<3>> nodes;
  };

  /**
   * Surface EMG of a fiber or muscle study (subsection "EMG"): every
   * `Output interval` the extracellular potential of the fibers in the
   * muscle box with its fat layer (VolumeConductor, on the undeformed
   * geometry), recorded at the electrodes of subsection "Electrodes" into
   * emg.csv (time_ms, then the monopolar, single- and double-differential
   * channels), drawn into emg.png, and phi_e on the skin as emg_skin.pvd.
   */
  class EmgRecorder
  {
  public:
    /// @p with_geometry: declare `Geometry` (a study whose body deforms).
    static void declare_parameters(dealii::ParameterHandler &prm, bool with_geometry = false);
    /// @p muscle_box: the extent of the muscle in x (along the fibers), y, z (cm).
    void parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file,
                          const std::array<double, 3> &muscle_box, bool with_geometry = false);

    bool   enabled() const { return interval_ms > 0; }
    double output_interval() const { return interval_ms; } ///< ms
    double skin_output_interval() const { return skin_interval_ms; } ///< ms

    /// Builds the conductor and locates this rank's @p fibers and the
    /// electrodes in it; opens emg.csv in @p directory. Line sources need
    /// no rank to know the fibers of the others; the bidomain source
    /// gathers every fiber's nodes (and at each sample Vm) on every rank.
    /// @p fiber_conductivity: sigma of the monodomain, mS/cm. Collective.
    void start(const std::vector<SourceFiber> &fibers, double fiber_conductivity, const std::string &directory,
               MPI_Comm comm, std::ostream *log);
    /// phi_e for @p vm_mV, Vm of this rank's fiber nodes (in the order of
    /// start()'s fibers), at time @p t_ms: a row of emg.csv, and a step of
    /// emg_skin.pvd if @p skin. @p positions: the current positions of the
    /// same nodes (cm), for the axial currents; nullptr: those of start().
    /// Collective.
    void record(double t_ms, const std::vector<double> &vm_mV, bool skin,
                const std::vector<dealii::Point<3>> *positions = nullptr);

    /// `Geometry = deformed`: the conductor follows the body.
    bool deformed() const { return on_deformed; }
    /// ms between rebuilds of a deformed conductor; 0: every 3D step.
    double geometry_update_interval() const { return update_interval_ms; }
    /// Where the body's displacement is wanted for each of this rank's
    /// conductor vertices: the vertex itself in the muscle, the nearest
    /// point of the muscle box in the fat layer (which moves with the
    /// muscle's surface beneath it).
    std::vector<dealii::Point<3>> deformation_points() const;
    /// Moves the conductor by @p u (cm) at deformation_points(). Collective.
    void deform(const std::vector<dealii::Tensor<1, 3>> &u);
    /// Closes emg.csv, draws emg.png and adds the EMG figures to @p summary
    /// (rank 0; nullptr on the others). Collective.
    void finish(io::SummaryWriter *summary, std::ostream *log);

  private:
    io::PolylineData skin_output() const;
    /// The bidomain source: the fiber node nearest to each of this rank's
    /// conductor vertices, and the exchange that brings their Vm. Collective.
    void find_bidomain_sources(const std::vector<SourceFiber> &fibers);

    // Parameters
    double             interval_ms = 0, skin_interval_ms = 1;
    bool               on_deformed = false;
    double             update_interval_ms = 0;
    SourceModel        source      = SourceModel::line_sources;
    double             fat_cm = 0, cell_cm = 0.1, volume_fraction = 0.8, tolerance = 1e-8;
    double             cross_section = 0; ///< cm^2 per fiber, 0: the fibers fill the muscle
    Conductivities     sigma;
    std::array<double, 3> box{{1, 1, 1}};
    ElectrodeLayout    layout;

    // State of a run
    MPI_Comm                                                          comm = MPI_COMM_WORLD;
    std::unique_ptr<dealii::parallel::distributed::Triangulation<3>> tria;
    std::unique_ptr<VolumeConductor>                                 conductor;
    std::vector<std::size_t>                                         offsets;
    std::vector<dealii::Point<3>>                                    nodes;
    double                                                           conductance = 0; ///< mS cm
    double                                                           bulk_sigma_volume = 0; ///< sigma_i,bulk V, mS cm^2
    double                                                           total_reference_length = 0; ///< cm
    std::unique_ptr<NodeExchange> vm_exchange; ///< bidomain: Vm of the nodes nearest to this rank's vertices
    std::vector<double>           needed_vm;
    std::vector<double>                                              current;
    io::TimeseriesWriter                                             csv;
    std::unique_ptr<io::PolylineSeries>                              skin_series;
    std::string                                                      directory;
    std::vector<double>                                              peak_to_peak_min, peak_to_peak_max;
    double                                                           solve_seconds = 0;
    unsigned long                                                    solves = 0, cg_iterations = 0;
  };
} // namespace myocem::emg

#endif

#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/emg/emg_recorder.h>
#include <myocem/io/plot.h>
#include <myocem/io/summary_writer.h>

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/timer.h>
#include <deal.II/boost_adaptors/bounding_box.h>
#include <deal.II/boost_adaptors/point.h>
#include <deal.II/numerics/rtree.h>

#include <boost/geometry/index/rtree.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>
#include <ostream>

namespace myocem::emg
{
  void transmembrane_currents(const std::vector<std::size_t> &offsets, const std::vector<dealii::Point<3>> &nodes,
                              const std::vector<double> &vm, const double conductance, std::vector<double> &current)
  {
    current.assign(nodes.size(), 0.0);
    for (std::size_t f = 0; f + 1 < offsets.size(); ++f)
      for (std::size_t k = offsets[f]; k + 1 < offsets[f + 1]; ++k)
        {
          // The axial current from node k to node k + 1 leaves the one and
          // enters the other through the membrane.
          const double axial = conductance * (vm[k + 1] - vm[k]) / nodes[k + 1].distance(nodes[k]);
          current[k] += axial;
          current[k + 1] -= axial;
        }
  }

  void EmgRecorder::declare_parameters(dealii::ParameterHandler &prm, const bool with_geometry)
  {
    prm.enter_subsection("EMG");
    if (with_geometry)
      prm.declare_entry("Geometry", "deformed", dealii::Patterns::Selection("deformed|undeformed"),
                        "deformed: the volume conductor follows the body (rebuilt after every 3D step; the fat "
                        "layer moves with the muscle surface beneath it; the fibers' current node spacing "
                        "gives their currents); undeformed: the reference box and fibers.");
    if (with_geometry)
      prm.declare_entry("Geometry update interval", "0", dealii::Patterns::Double(0),
                        "With Geometry = deformed: simulated time between rebuilds of the conductor on the "
                        "deformed body, ms (a whole multiple of the mechanics time step; each rebuild assembles "
                        "the operator and sets up the multigrid anew); 0: after every 3D step.");
    prm.declare_entry("Output interval", "0", dealii::Patterns::Double(0),
                      "Simulated time between EMG samples, ms (a whole multiple of the splitting step); 0: no EMG. "
                      "Each sample solves for the extracellular potential (doc/emg.md).");
    prm.declare_entry("Skin output interval", "1", dealii::Patterns::Double(0),
                      "Simulated time between steps of emg_skin.pvd, phi_e on the skin, ms (a whole multiple of "
                      "the EMG output interval); 0: none.");
    prm.declare_entry("Source", "line sources", dealii::Patterns::Selection("line sources|bidomain"),
                      "line sources: the fibers' transmembrane currents at their nodes; bidomain: Vm of the nearest "
                      "fiber node at each vertex of the mesh, source -div(sigma_i grad Vm).");
    prm.declare_entry("Fat layer thickness", "0", dealii::Patterns::Double(0),
                      "Thickness of the fat layer on the four faces of the muscle parallel to the fibers, cm; 0: "
                      "the skin is the muscle's surface. At least one cell (`Cell size`).");
    prm.declare_entry("Cell size", "0.1", dealii::Patterns::Double(0),
                      "Largest edge of the hexahedra of the volume conductor, cm.");
    prm.declare_entry("Fiber volume fraction", "0.8", dealii::Patterns::Double(0, 1),
                      "Part of the muscle's volume inside the fibers: the bulk intracellular conductivity along "
                      "the fibers is this times the monodomain's conductivity (none across them).");
    prm.declare_entry("Cross-section per fiber", "0", dealii::Patterns::Double(0),
                      "The cross-section of tissue each simulated fiber stands for, cm^2 (its line source "
                      "carries sigma_i,bulk times this times dVm/ds); 0: the fibers fill the muscle, the "
                      "muscle's volume over the fibers' total length. Set it when the fibers are a part of "
                      "the muscle only, such as one motor unit.");
    prm.declare_entry("Extracellular conductivity along fibers", "5", dealii::Patterns::Double(0),
                      "sigma_e along the fibers, mS/cm (5 mS/cm = 0.5 S/m).");
    prm.declare_entry("Extracellular conductivity across fibers", "1", dealii::Patterns::Double(0),
                      "sigma_e across the fibers, mS/cm.");
    prm.declare_entry("Fat conductivity", "0.5", dealii::Patterns::Double(0), "Conductivity of the fat layer, mS/cm.");
    prm.declare_entry("Solver tolerance", "1e-8", dealii::Patterns::Double(0),
                      "CG stops at this residual relative to that of the right-hand side.");
    ElectrodeLayout::declare_parameters(prm);
    prm.leave_subsection();
  }

  void EmgRecorder::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file,
                                     const std::array<double, 3> &muscle_box, const bool with_geometry)
  {
    box = muscle_box;
    prm.enter_subsection("EMG");
    interval_ms                = prm.get_double("Output interval");
    on_deformed                = with_geometry && prm.get("Geometry") == "deformed";
    update_interval_ms         = with_geometry ? prm.get_double("Geometry update interval") : 0.0;
    skin_interval_ms           = prm.get_double("Skin output interval");
    source                     = prm.get("Source") == "bidomain" ? SourceModel::bidomain : SourceModel::line_sources;
    fat_cm                     = prm.get_double("Fat layer thickness");
    cell_cm                    = prm.get_double("Cell size");
    volume_fraction            = prm.get_double("Fiber volume fraction");
    cross_section              = prm.get_double("Cross-section per fiber");
    sigma.extracellular_along  = prm.get_double("Extracellular conductivity along fibers");
    sigma.extracellular_across = prm.get_double("Extracellular conductivity across fibers");
    sigma.fat                  = prm.get_double("Fat conductivity");
    tolerance                  = prm.get_double("Solver tolerance");
    if (interval_ms > 0)
      layout.parse_parameters(prm, file, "EMG", box, fat_cm);
    prm.leave_subsection();
    if (interval_ms == 0)
      return;
    file.check(cell_cm > 0, "EMG/Cell size", "must be > 0");
    file.check(fat_cm == 0 || fat_cm >= cell_cm * (1 - 1e-9), "EMG/Fat layer thickness",
               "must be 0 or at least one cell of the conductor's mesh (`EMG/Cell size`)");
    file.check(volume_fraction > 0, "EMG/Fiber volume fraction", "must be > 0");
    file.check(sigma.extracellular_along > 0, "EMG/Extracellular conductivity along fibers", "must be > 0");
    file.check(sigma.extracellular_across > 0, "EMG/Extracellular conductivity across fibers", "must be > 0");
    file.check(sigma.fat > 0 || fat_cm == 0, "EMG/Fat conductivity", "must be > 0");
    file.check(tolerance > 0 && tolerance < 1, "EMG/Solver tolerance", "must lie in (0, 1)");
    file.check(source == SourceModel::line_sources || cross_section == 0, "EMG/Cross-section per fiber",
               "must be 0 with Source = bidomain: there the fibers fill the muscle, each the tissue nearest to it "
               "(a part of the muscle's fibers, such as one motor unit, needs line sources)");
    const double ratio = skin_interval_ms / interval_ms;
    file.check(skin_interval_ms == 0 || std::fabs(ratio - std::round(ratio)) < 1e-9 * ratio,
               "EMG/Skin output interval", "must be 0 or a whole multiple of `EMG/Output interval`");
  }

  void EmgRecorder::find_bidomain_sources(const std::vector<SourceFiber> &fibers)
  {
    // Each vertex takes Vm of the fiber node nearest to it in the whole
    // muscle (ties: the lowest fiber number, then node), found without a
    // list of all nodes: every rank sends its nodes to the ranks whose
    // vertices lie within a margin h of them; where a vertex's nearest
    // node is farther than h, every rank tries again with 2h. Vm then goes
    // point-to-point from the nodes' owners at every sample (NodeExchange).
    const unsigned n_ranks  = dealii::Utilities::MPI::n_mpi_processes(comm);
    const auto     vertices = conductor->own_vertices();
    const double   inf      = std::numeric_limits<double>::infinity();
    std::vector<double> box{inf, inf, inf, -inf, -inf, -inf}, boxes(6 * n_ranks);
    for (const auto &v : vertices)
      for (unsigned d = 0; d < 3; ++d)
        {
          box[d]     = std::min(box[d], v[d]);
          box[3 + d] = std::max(box[3 + d], v[d]);
        }
    MPI_Allgather(box.data(), 6, MPI_DOUBLE, boxes.data(), 6, MPI_DOUBLE, comm);
    // Beyond this margin every node reaches every rank.
    std::vector<double> extent(box);
    for (const auto &f : fibers)
      for (const auto &x : f.nodes)
        for (unsigned d = 0; d < 3; ++d)
          {
            extent[d]     = std::min(extent[d], x[d]);
            extent[3 + d] = std::max(extent[3 + d], x[d]);
          }
    double whole = 0;
    for (unsigned d = 0; d < 3; ++d)
      whole += std::pow(dealii::Utilities::MPI::max(extent[3 + d], comm) - dealii::Utilities::MPI::min(extent[d], comm), 2);
    whole = std::sqrt(whole);

    struct Candidate
    {
      dealii::Point<3>   x;
      unsigned long long fiber, node, key; ///< key: owner and position among its nodes
    };
    std::vector<unsigned long long> chosen(vertices.size());
    for (double h = cell_cm;; h *= 2)
      {
        std::map<unsigned, std::vector<double>> send; // x, y, z, fiber number, node, position
        std::size_t                             position = 0;
        for (const auto &f : fibers)
          for (std::size_t i = 0; i < f.nodes.size(); ++i, ++position)
            for (unsigned r = 0; r < n_ranks; ++r)
              {
                bool near = true;
                for (unsigned d = 0; d < 3 && near; ++d)
                  near = f.nodes[i][d] >= boxes[6 * r + d] - h && f.nodes[i][d] <= boxes[6 * r + 3 + d] + h;
                if (near)
                  send[r].insert(send[r].end(), {f.nodes[i][0], f.nodes[i][1], f.nodes[i][2], double(f.number),
                                                 double(i), double(position)});
              }
        std::vector<Candidate> candidates;
        for (const auto &[from, values] : dealii::Utilities::MPI::some_to_some(comm, send))
          for (std::size_t k = 0; k + 5 < values.size(); k += 6)
            candidates.push_back({dealii::Point<3>(values[k], values[k + 1], values[k + 2]),
                                  (unsigned long long)(values[k + 3]), (unsigned long long)(values[k + 4]),
                                  (static_cast<unsigned long long>(from) << 40) | (unsigned long long)(values[k + 5])});
        std::vector<dealii::Point<3>> points;
        for (const auto &c : candidates)
          points.push_back(c.x);
        bool found_all = true;
        if (!points.empty())
          {
            const auto tree = dealii::pack_rtree_of_indices(points);
            for (std::size_t v = 0; v < vertices.size() && found_all; ++v)
              {
                std::vector<unsigned int> hit;
                tree.query(boost::geometry::index::nearest(vertices[v], 1), std::back_inserter(hit));
                // Every candidate as near: the lowest fiber number and node
                // wins, whichever ranks sent them.
                const double reach = (vertices[v] - points[hit.front()]).norm() * (1 + 1e-12) + 1e-300;
                dealii::Point<3> lo = vertices[v], hi = vertices[v];
                for (unsigned d = 0; d < 3; ++d)
                  {
                    lo[d] -= reach;
                    hi[d] += reach;
                  }
                hit.clear();
                tree.query(boost::geometry::index::intersects(dealii::BoundingBox<3>(std::make_pair(lo, hi))),
                           std::back_inserter(hit));
                std::size_t best = hit.front();
                for (const auto k : hit)
                  {
                    const double dk = (vertices[v] - points[k]).norm_square(), db = (vertices[v] - points[best]).norm_square();
                    if (dk < db || (dk == db && std::tie(candidates[k].fiber, candidates[k].node) <
                                                    std::tie(candidates[best].fiber, candidates[best].node)))
                      best = k;
                  }
                chosen[v]  = candidates[best].key;
                found_all  = (vertices[v] - points[best]).norm() <= h;
              }
          }
        else
          found_all = vertices.empty();
        if (dealii::Utilities::MPI::min(int(found_all || h > whole), comm) == 1)
          break;
      }
    std::vector<unsigned long long> needed(chosen);
    std::sort(needed.begin(), needed.end());
    needed.erase(std::unique(needed.begin(), needed.end()), needed.end());
    std::vector<std::size_t> source(vertices.size());
    for (std::size_t v = 0; v < vertices.size(); ++v)
      source[v] = std::lower_bound(needed.begin(), needed.end(), chosen[v]) - needed.begin();
    constexpr unsigned long long position_mask = (1ULL << 40) - 1;
    vm_exchange = std::make_unique<NodeExchange>(
      std::vector<std::size_t>(needed.begin(), needed.end()), [](const std::size_t key) { return unsigned(key >> 40); },
      [](const std::size_t key) { return std::size_t(key & position_mask); }, comm);
    conductor->set_bidomain_sources(source);
  }

  void EmgRecorder::start(const std::vector<SourceFiber> &fibers, const double fiber_conductivity,
                          const std::string &dir, const MPI_Comm c, std::ostream *log)
  {
    comm      = c;
    directory = dir;
    tria      = std::make_unique<dealii::parallel::distributed::Triangulation<3>>(comm);
    make_conductor_mesh(*tria, box, fat_cm, cell_cm);
    sigma.intracellular_along  = volume_fraction * fiber_conductivity;
    sigma.intracellular_across = 0;
    conductor = std::make_unique<VolumeConductor>(*tria, sigma, dealii::Tensor<1, 3>({1., 0., 0.}),
                                                  dealii::Point<3>(0, -fat_cm, -fat_cm), tolerance);
    offsets = {0};
    nodes.clear();
    double total_length = 0;
    for (const auto &f : fibers)
      {
        nodes.insert(nodes.end(), f.nodes.begin(), f.nodes.end());
        offsets.push_back(nodes.size());
        for (std::size_t k = 0; k + 1 < f.nodes.size(); ++k)
          total_length += f.nodes[k + 1].distance(f.nodes[k]);
      }
    total_length = dealii::Utilities::MPI::sum(total_length, comm); // of all fibers of the muscle
    // Each fiber stands for the muscle's cross-section divided among the
    // fibers: the volume of the muscle per length of fiber.
    // Each fiber stands for a cross-section A_f: given, or the muscle's
    // volume per length of fiber (the fibers fill the muscle).
    bulk_sigma_volume = sigma.intracellular_along * box[0] * box[1] * box[2];
    conductance       = cross_section > 0 ? sigma.intracellular_along * cross_section :
                                            bulk_sigma_volume / std::max(total_length, 1e-300);
    total_reference_length = total_length;
    if (source == SourceModel::line_sources)
      conductor->set_line_sources(nodes);
    else
      find_bidomain_sources(fibers);
    conductor->set_probe_points(layout.points(box, fat_cm));
    peak_to_peak_min.assign(layout.channel_names().size(), std::numeric_limits<double>::infinity());
    peak_to_peak_max.assign(layout.channel_names().size(), -std::numeric_limits<double>::infinity());
    if (dealii::Utilities::MPI::this_mpi_process(comm) == 0)
      {
        auto columns = layout.channel_names();
        columns.insert(columns.begin(), "time_ms");
        csv.open(directory + "/emg.csv", columns);
      }
    if (skin_interval_ms > 0)
      skin_series = std::make_unique<io::PolylineSeries>(directory, "emg_skin", comm);
    if (log)
      *log << "  EMG: volume conductor of " << tria->n_global_active_cells() << " cells, " << conductor->n_dofs()
           << " unknowns, " << layout.n_monopolar() << " electrodes, "
           << (source == SourceModel::bidomain ? "bidomain source" : "line sources") << std::endl;
  }

  std::vector<dealii::Point<3>> EmgRecorder::deformation_points() const
  {
    auto points = conductor->vertex_points();
    for (auto &p : points)
      for (unsigned d = 1; d < 3; ++d)
        p[d] = std::clamp(p[d], 0.0, box[d]);
    return points;
  }

  void EmgRecorder::deform(const std::vector<dealii::Tensor<1, 3>> &u)
  {
    conductor->deform(u);
  }

  void EmgRecorder::record(const double t, const std::vector<double> &vm, const bool skin,
                           const std::vector<dealii::Point<3>> *positions)
  {
    dealii::Timer timer;
    if (source == SourceModel::line_sources)
      {
        if (positions)
          {
            // The tissue is incompressible: the volume each fiber stands for
            // stays, spread over its current length (of all fibers).
            const auto &moved_nodes = *positions;
            double      length      = 0;
            for (std::size_t f = 0; f + 1 < offsets.size(); ++f)
              for (std::size_t k = offsets[f]; k + 1 < offsets[f + 1]; ++k)
                length += moved_nodes[k + 1].distance(moved_nodes[k]);
            length = dealii::Utilities::MPI::sum(length, comm);
            // A given cross-section shrinks as the fibers lengthen.
            const double g = cross_section > 0 ? conductance * total_reference_length / std::max(length, 1e-300) :
                                                 bulk_sigma_volume / std::max(length, 1e-300);
            transmembrane_currents(offsets, moved_nodes, vm, g, current);
          }
        else
          transmembrane_currents(offsets, nodes, vm, conductance, current);
        conductor->solve_line_sources(current);
      }
    else
      {
        // Vm of the nodes nearest to this rank's vertices, from their owners.
        vm_exchange->exchange({&vm}, {&needed_vm});
        conductor->solve_bidomain(needed_vm);
      }
    const auto phi = conductor->probe_values();
    solve_seconds += timer.wall_time();
    ++solves;
    cg_iterations += conductor->last_iterations();
    const auto values = layout.channels(phi);
    for (std::size_t i = 0; i < values.size(); ++i)
      {
        peak_to_peak_min[i] = std::min(peak_to_peak_min[i], values[i]);
        peak_to_peak_max[i] = std::max(peak_to_peak_max[i], values[i]);
      }
    if (csv.is_open())
      {
        std::vector<double> row{t};
        row.insert(row.end(), values.begin(), values.end());
        csv.add_row(row);
      }
    if (skin && skin_series)
      skin_series->write(t, skin_output());
  }

  io::PolylineData EmgRecorder::skin_output() const
  {
    io::PolylineData    data;
    std::vector<double> phi;
    const auto         &u = conductor->potential();
    for (const auto &cell : conductor->dof_handler().active_cell_iterators())
      if (cell->is_locally_owned())
        for (const unsigned f : cell->face_indices())
          if (cell->face(f)->at_boundary() && cell->face(f)->boundary_id() == 1)
            {
              for (const unsigned v : {0u, 1u, 3u, 2u}) // deal.II's lexicographic order to VTK's
                {
                  const auto x = conductor->current_position(cell, f, v);
                  data.points.push_back({{x[0], x[1], x[2]}});
                  phi.push_back(u[cell->face(f)->vertex_dof_index(v, 0)]);
                }
              data.line_sizes.push_back(4);
            }
    data.fields.emplace_back("phi_e_mV", phi);
    data.vtk_cell_type = 9; // quad
    return data;
  }

  void EmgRecorder::finish(io::SummaryWriter *summary, std::ostream *log)
  {
    const double seconds    = dealii::Utilities::MPI::max(solve_seconds, comm);
    const auto   names      = layout.channel_names();
    std::vector<double> mono, sd, dd;
    for (std::size_t i = 0; i < names.size(); ++i)
      {
        const double range = solves ? peak_to_peak_max[i] - peak_to_peak_min[i] : 0.0;
        (names[i].rfind("sd_", 0) == 0 ? sd : names[i].rfind("dd_", 0) == 0 ? dd : mono).push_back(range);
      }
    if (csv.is_open())
      {
        csv.close();
        // The middle column of the grid, or the single electrodes.
        std::vector<io::PlotPanel> panels;
        const unsigned             c = layout.columns / 2;
        for (const char *kind : {"mono", "sd", "dd"})
          {
            io::PlotPanel panel{std::string(kind) == "mono" ? "monopolar (mV)" :
                                std::string(kind) == "sd"   ? "single differential (mV)" :
                                                              "double differential (mV)",
                                {}};
            for (const auto &n : names)
              if (n.rfind(std::string(kind) + "_", 0) == 0 && n.find("_c" + std::to_string(c) + "_mV") != std::string::npos)
                panel.columns.push_back(n);
            if (!panel.columns.empty())
              panels.push_back(panel);
          }
        if (panels.empty())
          panels.push_back({"phi_e (mV)", names});
        io::write_plot(directory + "/emg.csv", "emg", "surface EMG (middle column of the grid)", "time (ms)", panels,
                       log);
      }
    if (summary)
      {
        summary->add("emg_samples", double(solves));
        summary->add("emg_conductor_unknowns", double(conductor->n_dofs()));
        summary->add("emg_peak_to_peak_monopolar_mV", mono);
        if (!sd.empty())
          summary->add("emg_peak_to_peak_single_differential_mV", sd);
        if (!dd.empty())
          summary->add("emg_peak_to_peak_double_differential_mV", dd);
      }
    if (log)
      *log << "  EMG: " << solves << " solves, " << (solves ? seconds / solves : 0.0) << " s each, "
           << (solves ? double(cg_iterations) / solves : 0.0) << " CG iterations each" << std::endl;
  }
} // namespace myocem::emg

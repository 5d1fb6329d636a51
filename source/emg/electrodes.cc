#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/emg/electrodes.h>

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <cmath>
#include <sstream>

namespace myocem::emg
{
  void ElectrodeLayout::declare_parameters(dealii::ParameterHandler &prm)
  {
    prm.enter_subsection("Electrodes");
    prm.declare_entry("Rows", "0", dealii::Patterns::Integer(0, 1000),
                      "Rows of the electrode grid, one after the other along the fibers (x) unless `Orientation` "
                      "turns the grid; 0: no grid. The differential channels go from row to row.");
    prm.declare_entry("Orientation", "rows along fibers", dealii::Patterns::Selection("rows along fibers|rows across fibers"),
                      "rows along fibers: row r + 1 lies further along x than row r; rows across fibers: the grid "
                      "turned by 90 degrees on its face, rows following each other across the fibers.");
    prm.declare_entry("Columns", "1", dealii::Patterns::Integer(1, 1000), "Columns of the grid, across the fibers.");
    prm.declare_entry("Spacing", "0.8", dealii::Patterns::Double(0), "Distance between neighbouring electrodes, cm.");
    prm.declare_entry("Face", "top", dealii::Patterns::Selection("top|bottom|front|back"),
                      "The face of the skin that carries the grid: top (z = H + t), bottom (z = -t), front (y = "
                      "-t), back (y = W + t), with t the fat layer's thickness; across the fibers the columns go "
                      "along y on top and bottom, along z on front and back.");
    prm.declare_entry("Position along fibers", "-1", dealii::Patterns::Double(),
                      "x of the grid's centre, cm; -1: the middle of the muscle.");
    prm.declare_entry("Position across fibers", "-1", dealii::Patterns::Double(),
                      "The grid's centre across the fibers on its face (y or z), cm; -1: the middle of the face.");
    prm.declare_entry("Single electrodes", "", dealii::Patterns::Anything(),
                      "Further electrodes, each on the skin: x, y, z in cm, separated by semicolons, e.g. "
                      "`6, 1, 2.3; 3, 1, 2.3`.");
    prm.leave_subsection();
  }

  void ElectrodeLayout::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file,
                                         const std::string &section, const std::array<double, 3> &box,
                                         const double fat_cm)
  {
    prm.enter_subsection("Electrodes");
    rows              = prm.get_integer("Rows");
    rows_along_fibers = prm.get("Orientation") == "rows along fibers";
    columns           = prm.get_integer("Columns");
    spacing           = prm.get_double("Spacing");
    const auto name   = prm.get("Face");
    face              = name == "top" ? Face::top : name == "bottom" ? Face::bottom : name == "front" ? Face::front : Face::back;
    along             = prm.get_double("Position along fibers");
    across            = prm.get_double("Position across fibers");
    const auto text   = prm.get("Single electrodes");
    prm.leave_subsection();
    const std::string here = section + "/Electrodes/";

    const bool   across_is_y = face == Face::top || face == Face::bottom;
    const double across_max  = (across_is_y ? box[1] : box[2]) + fat_cm;
    if (along == -1)
      along = box[0] / 2;
    if (across == -1)
      across = (across_max - fat_cm) / 2;
    const double eps = 1e-9 * std::max({box[0], box[1], box[2]});
    if (rows > 0)
      {
        std::ostringstream range;
        range << "must keep the grid on the skin: along the fibers in [0, " << box[0] << "] cm, across them in ["
              << 0.0 - fat_cm << ", " << across_max << "] cm";
        const double half_along  = 0.5 * ((rows_along_fibers ? rows : columns) - 1) * spacing;
        const double half_across = 0.5 * ((rows_along_fibers ? columns : rows) - 1) * spacing;
        file.check(spacing > 0, here + "Spacing", "must be > 0");
        file.check(along - half_along >= -eps && along + half_along <= box[0] + eps, here + "Position along fibers",
                   range.str());
        file.check(across - half_across >= -fat_cm - eps && across + half_across <= across_max + eps,
                   here + "Position across fibers", range.str());
      }

    singles.clear();
    for (const auto &item : dealii::Utilities::split_string_list(text, ';'))
      {
        const auto parts = dealii::Utilities::split_string_list(item, ',');
        bool       ok    = parts.size() == 3;
        dealii::Point<3> p;
        for (unsigned d = 0; d < 3 && ok; ++d)
          try
            {
              std::size_t used = 0;
              p[d]             = std::stod(parts[d], &used);
              ok               = used == parts[d].size();
            }
          catch (...)
            {
              ok = false;
            }
        file.check(ok, here + "Single electrodes", "'" + item + "' is not a point x, y, z in cm");
        const double lo[3] = {0, 0.0 - fat_cm, 0.0 - fat_cm}, hi[3] = {box[0], box[1] + fat_cm, box[2] + fat_cm};
        bool         inside = true, on_skin = false;
        for (unsigned d = 0; d < 3; ++d)
          inside = inside && p[d] >= lo[d] - eps && p[d] <= hi[d] + eps;
        for (unsigned d = 1; d < 3; ++d)
          on_skin = on_skin || std::fabs(p[d] - lo[d]) < eps || std::fabs(p[d] - hi[d]) < eps;
        std::ostringstream what;
        what << "the electrode at (" << item << ") is not on the skin: y = " << lo[1] << " or " << hi[1]
             << ", or z = " << lo[2] << " or " << hi[2] << " cm, with x in [0, " << box[0] << "] cm";
        file.check(inside && on_skin, here + "Single electrodes", what.str());
        singles.push_back(p);
      }
    file.check(rows > 0 || !singles.empty(), here + "Rows", "the EMG needs electrodes: a grid (Rows > 0) or single electrodes");
  }

  std::vector<dealii::Point<3>> ElectrodeLayout::points(const std::array<double, 3> &box, const double fat_cm) const
  {
    std::vector<dealii::Point<3>> result;
    for (unsigned r = 0; r < rows; ++r)
      for (unsigned c = 0; c < columns; ++c)
        {
          const double dr = (r - 0.5 * (rows - 1.0)) * spacing, dc = (c - 0.5 * (columns - 1.0)) * spacing;
          const double x  = along + (rows_along_fibers ? dr : dc);
          const double q  = across + (rows_along_fibers ? dc : dr);
          switch (face)
            {
              case Face::top: result.emplace_back(x, q, box[2] + fat_cm); break;
              case Face::bottom: result.emplace_back(x, q, -fat_cm); break;
              case Face::front: result.emplace_back(x, -fat_cm, q); break;
              case Face::back: result.emplace_back(x, box[1] + fat_cm, q); break;
            }
        }
    result.insert(result.end(), singles.begin(), singles.end());
    return result;
  }

  std::vector<std::string> ElectrodeLayout::channel_names() const
  {
    std::vector<std::string> names;
    const auto name = [&](const char *kind, unsigned r, unsigned c) {
      names.push_back(std::string(kind) + "_r" + std::to_string(r) + "_c" + std::to_string(c) + "_mV");
    };
    for (unsigned r = 0; r < rows; ++r)
      for (unsigned c = 0; c < columns; ++c)
        name("mono", r, c);
    for (unsigned r = 0; r + 1 < rows; ++r)
      for (unsigned c = 0; c < columns; ++c)
        name("sd", r, c);
    for (unsigned r = 1; r + 1 < rows; ++r)
      for (unsigned c = 0; c < columns; ++c)
        name("dd", r, c);
    for (std::size_t k = 0; k < singles.size(); ++k)
      names.push_back("electrode_" + std::to_string(k) + "_mV");
    return names;
  }

  std::vector<double> ElectrodeLayout::channels(const std::vector<double> &phi) const
  {
    const auto at = [&](unsigned r, unsigned c) { return phi[std::size_t(r) * columns + c]; };
    std::vector<double> result;
    for (unsigned r = 0; r < rows; ++r)
      for (unsigned c = 0; c < columns; ++c)
        result.push_back(at(r, c));
    for (unsigned r = 0; r + 1 < rows; ++r)
      for (unsigned c = 0; c < columns; ++c)
        result.push_back(at(r + 1, c) - at(r, c));
    for (unsigned r = 1; r + 1 < rows; ++r)
      for (unsigned c = 0; c < columns; ++c)
        result.push_back(at(r + 1, c) - 2 * at(r, c) + at(r - 1, c));
    for (std::size_t k = 0; k < singles.size(); ++k)
      result.push_back(phi[std::size_t(rows) * columns + k]);
    return result;
  }
} // namespace myocem::emg

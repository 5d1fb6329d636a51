#ifndef MYOCEM_EMG_ELECTRODES_H
#define MYOCEM_EMG_ELECTRODES_H

#include <deal.II/base/point.h>

#include <array>
#include <string>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace myocem
{
  class ParameterFile;
}

namespace myocem::emg
{
  /**
   * The electrodes on the skin (subsection "EMG/Electrodes"): a grid of
   * rows x columns electrodes on one face of the skin, rows along the
   * fibers (x) and columns across them, or turned by 90 degrees, centred at
   * a given position, and any number of single electrodes. The channels are
   *  - monopolar: phi_e at each electrode against the grounded point;
   *  - single differential: phi_e(r + 1, c) - phi_e(r, c), from row to row;
   *  - double differential: phi_e(r + 1, c) - 2 phi_e(r, c) + phi_e(r - 1, c);
   *  - each single electrode, monopolar.
   * The skin is the outer surface parallel to the fibers of the muscle box
   * [0, L] x [0, W] x [0, H] with its fat layer of thickness t: the faces
   * y = -t, y = W + t, z = -t, z = H + t.
   */
  struct ElectrodeLayout
  {
    enum class Face
    {
      top,    ///< z = H + t, columns along y
      bottom, ///< z = -t, columns along y
      front,  ///< y = -t, columns along z
      back    ///< y = W + t, columns along z
    };

    unsigned                       rows = 0, columns = 0;
    bool                           rows_along_fibers = true; ///< false: the grid turned by 90 degrees on its face
    double                         spacing = 0.8;      ///< cm
    Face                           face    = Face::top;
    double                         along = 0, across = 0; ///< centre of the grid on the face, cm
    std::vector<dealii::Point<3>>  singles;            ///< cm

    static void declare_parameters(dealii::ParameterHandler &prm);
    /// Checks that every electrode lies on the skin of @p box with fat
    /// layer @p fat_cm; InputError naming the entry otherwise.
    void parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file, const std::string &section,
                          const std::array<double, 3> &box, double fat_cm);

    /// The grid's electrodes row by row, then the single ones (cm).
    std::vector<dealii::Point<3>> points(const std::array<double, 3> &box, double fat_cm) const;
    /// Names of the channels (with their unit), in the order of channels().
    std::vector<std::string> channel_names() const;
    /// The channels from phi_e at points() (mV).
    std::vector<double> channels(const std::vector<double> &potential) const;
    std::size_t         n_monopolar() const { return std::size_t(rows) * columns + singles.size(); }
  };
} // namespace myocem::emg

#endif

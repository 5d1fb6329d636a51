#include <myocem/base/input_error.h>
#include <myocem/base/output_directory.h>
#include <myocem/cell/state_file.h>
#include <myocem/io/summary_writer.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace myocem::cell
{
  void write_state_file(const std::string &path, const CellModel &model, const std::vector<double> &y,
                        const double time_ms)
  {
    std::ostringstream out;
    out << "# myocem cell state\n# model = " << model.name() << "\n# time_ms = "
        << io::json_number(time_ms) << "\n";
    for (unsigned k = 0; k < model.n_states(); ++k)
      out << model.kernels().state_names[k] << " = " << io::json_number(y[k]) << "\n";
    write_file_atomically(path, out.str());
  }

  std::vector<double> read_state_file(const std::string &path, const CellModel &model)
  {
    std::ifstream in(path);
    if (!in)
      throw InputError(path + ": the state file cannot be opened");
    std::vector<double> y(model.n_states(), std::nan(""));
    std::vector<bool>   seen(model.n_states(), false);
    std::string         line;
    unsigned            number = 0;
    while (std::getline(in, line))
      {
        ++number;
        const std::string where = path + ":" + std::to_string(number) + ": ";
        line                    = line.substr(0, line.find('#'));
        if (line.find_first_not_of(" \t\r") == std::string::npos)
          continue;
        const auto eq = line.find('=');
        if (eq == std::string::npos)
          throw InputError(where + "expected 'component/variable = value'");
        std::string name = line.substr(0, eq);
        name.erase(name.find_last_not_of(" \t") + 1);
        name.erase(0, name.find_first_not_of(" \t"));
        unsigned k;
        try
          {
            k = model.state_index_by_name(name);
          }
        catch (const InputError &e)
          {
            throw InputError(where + e.what());
          }
        std::istringstream value(line.substr(eq + 1));
        if (!(value >> y[k]) || !std::isfinite(y[k]))
          throw InputError(where + "the value of '" + name + "' is not a finite number");
        if (seen[k])
          throw InputError(where + "'" + name + "' is given twice");
        seen[k] = true;
      }
    for (unsigned k = 0; k < model.n_states(); ++k)
      if (!seen[k])
        throw InputError(path + ": state '" + std::string(model.kernels().state_names[k]) +
                         "' is missing");
    return y;
  }
} // namespace myocem::cell

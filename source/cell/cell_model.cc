#include <myocem/base/input_error.h>
#include <myocem/base/names.h>
#include <myocem/base/parameter_file.h>
#include <myocem/cell/cell_model.h>
#include <myocem/io/summary_writer.h>

#include <deal.II/base/parameter_handler.h>

#include <map>

namespace myocem::cell
{
  namespace
  {
    std::map<std::string, const GeneratedModel *> &registry()
    {
      static std::map<std::string, const GeneratedModel *> models;
      return models;
    }
  } // namespace

  bool register_generated_model(const GeneratedModel &model)
  {
    registry()[model.name] = &model;
    return true;
  }

  std::vector<std::string> model_names()
  {
    return keys_of(registry());
  }

  std::string model_names_pattern()
  {
    return selection_pattern(model_names());
  }

  const GeneratedModel &find_model(const std::string &name)
  {
    const auto it = registry().find(name);
    if (it == registry().end())
      throw InputError("unknown cell model '" + name + "'; known: " + model_names_pattern());
    return *it->second;
  }

  CellModel::CellModel(const std::string &name)
    : model(&find_model(name))
    , parameter_values(model->parameter_defaults, model->parameter_defaults + model->n_parameters)
  {}

  void CellModel::declare_parameters(dealii::ParameterHandler &prm, const std::string &default_model)
  {
    prm.enter_subsection("Cell model");
    prm.declare_entry("Model", default_model, dealii::Patterns::Selection(model_names_pattern()),
                      "The cell model at every point: a model generated from CellML (see "
                      "doc/cell_models.md; `myocem --list-studies` and models/*.roles).");
    prm.declare_entry("Initial state file", "", dealii::Patterns::FileName(),
                      "A state file written by an earlier run (one `name = value` per line). "
                      "Empty: the model's own initial state.");
    // Every model's overridable parameters, each in the model's subsection, so
    // that the .prm file can set those of the model it selects.
    for (const auto &[name, gm] : registry())
      {
        prm.enter_subsection(name);
        for (unsigned k = 0; k < gm->n_parameters; ++k)
          prm.declare_entry(gm->parameter_names[k],
                            io::json_number(gm->parameter_defaults[k]),
                            dealii::Patterns::Double(),
                            std::string("Model constant in ") + gm->parameter_units[k] +
                              " (CellML default).");
        prm.leave_subsection();
      }
    prm.leave_subsection();
  }

  void CellModel::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &)
  {
    prm.enter_subsection("Cell model");
    model = &find_model(prm.get("Model"));
    prm.leave_subsection();
    read_parameters(prm);
  }

  void CellModel::read_parameters(dealii::ParameterHandler &prm)
  {
    prm.enter_subsection("Cell model");
    parameter_values.assign(model->n_parameters, 0.0);
    prm.enter_subsection(model->name);
    for (unsigned k = 0; k < model->n_parameters; ++k)
      parameter_values[k] = prm.get_double(model->parameter_names[k]);
    prm.leave_subsection();
    prm.leave_subsection();
  }

  std::vector<double> CellModel::initial_state() const
  {
    return std::vector<double>(model->initial_state, model->initial_state + model->n_states);
  }

  bool CellModel::has_state_role(const std::string &role) const
  {
    for (unsigned r = 0; r < model->n_state_roles; ++r)
      if (role == model->state_roles[r].role)
        return true;
    return false;
  }

  unsigned CellModel::state_index(const std::string &role) const
  {
    for (unsigned r = 0; r < model->n_state_roles; ++r)
      if (role == model->state_roles[r].role)
        return model->state_roles[r].index;
    throw InputError("cell model '" + std::string(model->name) + "' has no state with role '" +
                     role + "' in its role map");
  }

  namespace
  {
    unsigned index_in(const char *const *names, const unsigned n, const std::string &name,
                      const std::string &what, const char *model)
    {
      for (unsigned k = 0; k < n; ++k)
        if (name == names[k])
          return k;
      throw InputError("cell model '" + std::string(model) + "' has no " + what + " '" + name + "'");
    }
  } // namespace

  unsigned CellModel::parameter_index(const std::string &name) const
  {
    return index_in(model->parameter_names, model->n_parameters, name, "parameter", model->name);
  }

  void CellModel::set_parameter(const std::string &name, const double value)
  {
    parameter_values[parameter_index(name)] = value;
  }

  double CellModel::parameter(const std::string &name) const
  {
    return parameter_values[parameter_index(name)];
  }

  unsigned CellModel::input_index(const std::string &label) const
  {
    return index_in(model->input_names, model->n_inputs, label, "input", model->name);
  }

  unsigned CellModel::output_index(const std::string &label) const
  {
    return index_in(model->output_names, model->n_outputs, label, "output", model->name);
  }

  unsigned CellModel::state_index_by_name(const std::string &name) const
  {
    for (unsigned k = 0; k < model->n_states; ++k)
      if (name == model->state_names[k])
        return k;
    throw InputError("cell model '" + std::string(model->name) + "' has no state '" + name + "'");
  }
} // namespace myocem::cell

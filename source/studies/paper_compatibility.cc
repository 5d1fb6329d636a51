// The switches of subsection `Paper compatibility` shared by the studies.

#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/cell/cell_model.h>
#include <myocem/studies/paper_compatibility.h>

#include <deal.II/base/parameter_handler.h>

namespace myocem::studies::paper_compatibility
{
  void declare_cooperativity_bracket(dealii::ParameterHandler &prm)
  {
    prm.declare_entry(
      "Cooperativity bracket", "as model", dealii::Patterns::Selection("as model|squared"),
      "Exponent of the cooperativity bracket of eq. 7 (Heidlauf & Roehrle 2014). as model: the cell "
      "model's parameter heidlauf_xb/cooperativity_exponent (1, as the model section writes eq. 7, "
      "unless subsection Cell model sets it); squared: 2 for every fiber type, as in the Razumova-type "
      "CellML files of the paper's group. B(fs_max, 0) is calibrated for the exponent in use.");
  }

  void apply_cooperativity_bracket(const dealii::ParameterHandler &prm, const ParameterFile &file,
                                   const std::initializer_list<cell::CellModel *> models)
  {
    if (prm.get("Cooperativity bracket") != "squared")
      return;
    const std::string entry = "Paper compatibility/Cooperativity bracket";
    for (cell::CellModel *model : models)
      try
        {
          model->set_parameter("heidlauf_xb/cooperativity_exponent", 2);
        }
      catch (const InputError &e)
        {
          throw InputError(file.where(entry) + "entry '" + entry + "': squared needs cell models with " +
                           "the Heidlauf & Roehrle 2014 cooperativity bracket: " + e.what());
        }
  }

  void check_cooperativity_exponent(const ParameterFile &file, const std::initializer_list<const cell::CellModel *> models)
  {
    for (const cell::CellModel *m : models)
      {
        double exponent = 1;
        try
          {
            exponent = m->parameter("heidlauf_xb/cooperativity_exponent");
          }
        catch (const InputError &)
          {
            continue; // a model without the extension's bracket
          }
        file.check(exponent == 1 || exponent == 2, "Cell model/" + m->name() + "/heidlauf_xb/cooperativity_exponent",
                   "must be 1 or 2 (eq. 7 of Heidlauf & Roehrle 2014)");
      }
  }
} // namespace myocem::studies::paper_compatibility

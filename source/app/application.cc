#include <myocem/app/application.h>
#include <myocem/base/collective.h>
#include <myocem/base/input_error.h>
#include <myocem/base/output_directory.h>
#include <myocem/base/parameter_file.h>
#include <myocem/io/summary_writer.h>
#include <myocem/studies/study.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <dlfcn.h>

#include <iostream>
#include <sstream>

namespace myocem
{
  namespace
  {
    const char *const default_study = "single cell";

    const char *const usage =
      "Usage: myocem [options] FILE.prm\n"
      "\n"
      "Runs the study that FILE.prm selects with `set Study type = ...`.\n"
      "\n"
      "Options:\n"
      "  -o, --output-directory DIR  write all output into DIR (overrides `Output directory`)\n"
      "  --overwrite                 replace the output of an earlier run in that directory\n"
      "  --restart                   go on from the latest checkpoint of the run in that directory\n"
      "                              (same FILE.prm and rank count; `Checkpoint interval`)\n"
      "  --print-parameters [STUDY]  print every parameter of STUDY (default: single cell),\n"
      "                              documented, as a .prm file that myocem accepts back\n"
      "  --list-studies              list the study types\n"
      "  --check                     read and check FILE.prm (and the files it names), run nothing\n"
      "  -h, --help                  show this text\n"
      "\n"
      "Exit status: 0 success, 2 bad input (nothing written), 3 the run failed or a\n"
      "figure could not be measured (written as null in summary.json), 4 stopped by\n"
      "SIGTERM or SIGINT (go on from the latest checkpoint with --restart).\n";

    void declare_top_level(dealii::ParameterHandler &prm, const std::string &study)
    {
      prm.declare_entry("Study type", study,
                        dealii::Patterns::Selection(studies::study_names_pattern()),
                        "The numerical experiment to run. Each study type declares its own "
                        "subsections below; `myocem --print-parameters TYPE` lists them.");
      prm.declare_entry("Output directory", "", dealii::Patterns::Anything(),
                        "Directory that receives every output file of the run, relative to the "
                        "working directory. Empty: output/<name of the .prm file without .prm>. "
                        "The command-line option -o DIR overrides it.");
      prm.declare_entry("Additional shared libraries", "",
                        dealii::Patterns::List(dealii::Patterns::FileName()),
                        "Comma-separated shared libraries (plugins) to load before the parameters "
                        "are read: user-defined studies, materials and cell models register "
                        "themselves when loaded. Relative paths are relative to the .prm file.");
    }
  } // namespace

  CommandLine parse_command_line(const std::vector<std::string> &args)
  {
    CommandLine cl;
    for (std::size_t i = 0; i < args.size(); ++i)
      {
        const std::string &a = args[i];
        if (a == "-h" || a == "--help")
          cl.help = true;
        else if (a == "--overwrite")
          cl.overwrite = true;
        else if (a == "--restart")
          cl.restart = true;
        else if (a == "--list-studies")
          cl.list_studies = true;
        else if (a == "--check")
          cl.check_only = true;
        else if (a == "--print-parameters")
          {
            cl.print_parameters = true;
            // The study name may have several words: take all that follow.
            std::string study;
            while (i + 1 < args.size() && args[i + 1].rfind("-", 0) != 0)
              study += (study.empty() ? "" : " ") + args[++i];
            cl.print_study = study;
          }
        else if (a == "-o" || a == "--output-directory")
          {
            if (i + 1 >= args.size())
              throw InputError("option " + a + " needs a directory");
            cl.output_directory = args[++i];
          }
        else if (a.rfind("--output-directory=", 0) == 0)
          cl.output_directory = a.substr(19);
        else if (!a.empty() && a[0] == '-')
          throw InputError("unknown option '" + a + "' (see myocem --help)");
        else if (cl.parameter_file.empty())
          cl.parameter_file = a;
        else
          throw InputError("more than one parameter file given ('" + cl.parameter_file + "' and '" +
                           a + "')");
      }
    if (!cl.help && !cl.print_parameters && !cl.list_studies && cl.parameter_file.empty())
      throw InputError("no parameter file given\n" + std::string(usage));
    return cl;
  }

  void load_shared_libraries(const std::vector<std::string> &libraries, const std::string &where)
  {
    for (const auto &lib : libraries)
      if (dlopen(lib.c_str(), RTLD_NOW | RTLD_GLOBAL) == nullptr)
        throw InputError(where + "entry 'Additional shared libraries': cannot load '" + lib +
                         "': " + dlerror());
  }

  int run_application(const CommandLine &cl, MPI_Comm comm)
  {
    const bool    root = dealii::Utilities::MPI::this_mpi_process(comm) == 0;
    std::ostream *log  = root ? &std::cout : nullptr;

    if (cl.help)
      {
        if (root)
          std::cout << usage;
        return 0;
      }
    if (cl.list_studies)
      {
        if (root)
          for (const auto &name : studies::study_names())
            std::cout << name << "\n    " << studies::find_study(name).description << "\n";
        return 0;
      }
    if (cl.print_parameters)
      {
        const std::string name = cl.print_study.empty() ? default_study : cl.print_study;
        const auto       &info = studies::find_study(name);
        dealii::ParameterHandler prm;
        declare_top_level(prm, name);
        info.declare_parameters(prm);
        if (root)
          prm.print_parameters(std::cout, dealii::ParameterHandler::PRM);
        return 0;
      }

    // 1. Read and check all input; nothing is written before this is done.
    const ParameterFile file(cl.parameter_file);
    {
      std::vector<std::string> libs;
      for (const auto &lib : dealii::Utilities::split_string_list(
             file.top_level_value("Additional shared libraries", "")))
        libs.push_back(file.resolve_path(lib));
      load_shared_libraries(libs, file.where("Additional shared libraries"));
    }
    const std::string study_name = file.top_level_value("Study type", default_study);
    const studies::StudyInfo *info = nullptr;
    try
      {
        info = &studies::find_study(study_name);
      }
    catch (const InputError &e)
      {
        throw InputError(file.where("Study type") + "entry 'Study type': " + e.what());
      }
    dealii::ParameterHandler prm;
    declare_top_level(prm, default_study);
    info->declare_parameters(prm);
    file.parse_into(prm);
    if (!cl.output_directory.empty())
      prm.set("Output directory", cl.output_directory);
    std::unique_ptr<Study> study = info->create();
    try
      {
        study->parse_parameters(prm, file);
      }
    catch (const dealii::ExceptionBase &e)
      {
        // A value that matched its pattern and still cannot be read as what
        // it declares (deal.II's Double pattern lets through values that
        // get_double then refuses; found by the parameter fuzzer).
        throw InputError(file.unreadable_value_message(e.what()));
      }
    if (cl.check_only)
      {
        if (root)
          std::cout << "myocem: " << cl.parameter_file << " is valid (study '" << study_name << "')" << std::endl;
        return 0;
      }

    // 2. Prepare the output directory and record the parameters as used.
    const OutputDirectory output(prm.get("Output directory"), cl.parameter_file);
    on_root_collectively(comm, [&]() {
      std::ostringstream used;
      prm.print_parameters(used, dealii::ParameterHandler::ShortPRM);
      if (cl.restart)
        output.prepare_restart(used.str());
      else
        {
          output.prepare(cl.overwrite);
          write_file_atomically(output.file("used_parameters.prm"), used.str());
        }
    });
    if (root)
      std::cout << "myocem: study '" << study_name << "' from " << cl.parameter_file
                << ", output in " << output.path() << "/" << std::endl;

    // 3. Run.
    io::SummaryWriter summary;
    RunContext        context{comm, &output, &file, log, &summary};
    context.restart = cl.restart;
    try
      {
        study->run(context);
      }
    catch (const InputError &)
      {
        // Input that only the run could judge (it is refused on every rank
        // alike): no output is left of it, as of input refused before.
        if (root && !cl.restart)
          output.discard();
        throw;
      }

    int status = 0;
    if (root)
      {
        summary.write(output.file("summary.json"));
        const auto missing = summary.missing();
        if (!missing.empty())
          {
            std::cerr << "myocem: error: the study could not measure:";
            for (const auto &key : missing)
              std::cerr << " " << key;
            std::cerr << " (written as null in summary.json)" << std::endl;
            status = 3;
          }
        else
          std::cout << "myocem: done; summary in " << output.file("summary.json") << std::endl;
      }
    // Every rank exits with rank 0's verdict, so mpirun reports it too.
    return dealii::Utilities::MPI::broadcast(comm, status, 0);
  }
} // namespace myocem

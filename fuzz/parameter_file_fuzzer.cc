// libFuzzer target for the parameter reader: arbitrary bytes as a .prm file
// through `myocem --check` (scan of the file with its line numbers, the
// study's declarations, deal.II's parser, the study's own consistency
// checks). Every input must end in success or a clear InputError; a crash,
// a hang or a sanitizer report is a bug. ParameterFile is compiled into the
// target so that libFuzzer sees its coverage.
#include <myocem/app/application.h>
#include <myocem/base/input_error.h>

#include <deal.II/base/mpi.h>

#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>

namespace
{
  std::string input_file;
}

extern "C" int LLVMFuzzerInitialize(int *argc, char ***argv)
{
  static dealii::Utilities::MPI::MPI_InitFinalize mpi(*argc, *argv, 1);
  input_file = "myocem-fuzz-" + std::to_string(getpid()) + ".prm";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
  {
    std::ofstream out(input_file, std::ios::binary);
    out.write(reinterpret_cast<const char *>(data), static_cast<std::streamsize>(size));
  }
  myocem::CommandLine command_line;
  command_line.parameter_file = input_file;
  command_line.check_only     = true;
  try
    {
      myocem::run_application(command_line, MPI_COMM_SELF);
    }
  catch (const myocem::InputError &)
    {
      // the expected answer to bad input
    }
  return 0;
}

// libFuzzer target of the CellML reader and code generator, which are
// Python (source/cell/codegen): an embedded interpreter runs
// tests/fuzz/cellml_fuzz_target.py on each input. libFuzzer's own coverage
// counters see only this file, so a trace function feeds it the coverage of
// the Python code instead: each pair of consecutive (code object, line)
// events bumps one of libFuzzer's extra counters, as an edge of the Python
// program. Any exception other than CellMLError (with a message) aborts,
// which libFuzzer reports as a crash and keeps the input.
#include <Python.h>
#include <frameobject.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace
{
  constexpr std::size_t n_counters = 1 << 16;
  // libFuzzer reads the counters of this section after each input.
  __attribute__((used, section("__libfuzzer_extra_counters"))) std::uint8_t python_edges[n_counters];

  std::uintptr_t previous_location = 0;
  PyObject      *test_one          = nullptr;

  int trace_lines(PyObject *, PyFrameObject *frame, const int what, PyObject *)
  {
    if (what != PyTrace_LINE && what != PyTrace_CALL)
      return 0;
    PyCodeObject        *code     = PyFrame_GetCode(frame);
    const std::uintptr_t location = (reinterpret_cast<std::uintptr_t>(code) >> 4) * 0x9E3779B97F4A7C15ull +
                                    static_cast<std::uintptr_t>(PyFrame_GetLineNumber(frame));
    Py_DECREF(code);
    const std::uintptr_t edge = (location ^ (previous_location >> 1)) % n_counters;
    if (python_edges[edge] < 255)
      ++python_edges[edge];
    previous_location = location;
    return 0;
  }

  [[noreturn]] void fail(const char *what)
  {
    std::fprintf(stderr, "cellml_fuzzer: %s\n", what);
    if (PyErr_Occurred())
      PyErr_Print();
    std::abort();
  }
} // namespace

extern "C" int LLVMFuzzerInitialize(int *, char ***)
{
  Py_InitializeEx(0); // no Python signal handlers: libFuzzer owns the signals
  PyObject *sys_path = PySys_GetObject("path");
  PyObject *dir      = PyUnicode_FromString(MYOCEM_SOURCE_DIR "/tests/fuzz");
  if (!sys_path || !dir || PyList_Insert(sys_path, 0, dir) != 0)
    fail("cannot set sys.path");
  Py_DECREF(dir);
  PyObject *module = PyImport_ImportModule("cellml_fuzz_target");
  if (!module)
    fail("cannot import tests/fuzz/cellml_fuzz_target.py");
  test_one = PyObject_GetAttrString(module, "test_one");
  if (!test_one)
    fail("tests/fuzz/cellml_fuzz_target.py has no test_one");
  PyEval_SetTrace(trace_lines, nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, const std::size_t size)
{
  PyObject *input = PyBytes_FromStringAndSize(reinterpret_cast<const char *>(data), Py_ssize_t(size));
  previous_location = 0;
  PyObject *result  = PyObject_CallOneArg(test_one, input);
  Py_DECREF(input);
  if (!result)
    fail("the generator raised something other than CellMLError (traceback below)");
  Py_DECREF(result);
  return 0;
}

"""scripts/paper_results_table.py: the default studies and the OpenCMISS-
compatible variant, run at different times, make one page with the
variant's table below the default one of each figure."""
import importlib.machinery
import importlib.util
import json
import os
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "..", "..", "scripts", "paper_results_table.py")


def load_script():
    loader = importlib.machinery.SourceFileLoader("paper_results_table", SCRIPT)
    spec = importlib.util.spec_from_loader(loader.name, loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def write_run(results_dir, run, summary):
    os.makedirs(os.path.join(results_dir, run))
    with open(os.path.join(results_dir, run, "summary.json"), "w") as f:
        json.dump(summary, f)


class PaperResultsTable(unittest.TestCase):
    def test_default_and_variant_make_one_page(self):
        table = load_script()
        with tempfile.TemporaryDirectory() as tmp:
            default, variant = os.path.join(tmp, "default"), os.path.join(tmp, "variant")
            page = os.path.join(tmp, "doc", "results.md")
            os.makedirs(os.path.dirname(page))
            write_run(default, "fig10_twitch_spa", {"twitch_rise_time_ms": 41.69})
            write_run(default, "half_sarcomere_twitch", {"twitch_rise_time_ms": 15.14})
            table.main(["", default, page])
            write_run(variant, "fig10_twitch_spa", {"twitch_rise_time_ms": 36.6})
            table.main(["", variant, page, "--variant", "opencmiss"])
            text = open(page).read()
            fig10 = text[text.index("## fig10"):]
            default_at = fig10.index("| twitch_rise_time_ms | 41.69 |")
            variant_at = fig10.index("### fig10, OpenCMISS-compatible variant")
            self.assertLess(default_at, variant_at)
            self.assertIn("| twitch_rise_time_ms | 36.6 |", fig10[variant_at:])
            self.assertIn("## half_sarcomere", text)
            # The default runs were kept when the variant was written, and
            # the variant's missing half-sarcomere twitch is named.
            self.assertTrue(os.path.isfile(os.path.join(tmp, "doc", "results", "fig10_twitch_spa.summary.json")))
            self.assertTrue(os.path.isfile(os.path.join(tmp, "doc", "results", "opencmiss",
                                                        "fig10_twitch_spa.summary.json")))
            missing = text[text.index("No summary of the OpenCMISS-compatible variant"):]
            self.assertIn("`half_sarcomere_twitch`", missing)
            self.assertNotIn("`fig10_twitch_spa`", missing.split("\n")[0])


if __name__ == "__main__":
    unittest.main()

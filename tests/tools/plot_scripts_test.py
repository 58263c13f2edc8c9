#!/usr/bin/python3
"""scripts/plot-run and scripts/plot-trials: the PNGs they draw, and their errors on bad data;
scripts/trials-budget: the failure table it prints from trial lines;
scripts/figures-tables: the tables it writes into a document from benchmark outputs.

Usage: plot_scripts_test.py REPO_ROOT. The plot data and trial lines are written here in
the formats control_client --plots and sim_trials write (vgrasp.plot_data/1, trials.jsonl);
the C++ side of the format is tested in behaviour_test (PlotData.*).
"""
import json
import math
import os
import struct
import subprocess
import sys
import tempfile
import unittest

ROOT = sys.argv.pop(1) if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


def run(script, folder):
    return subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "scripts", script), folder],
                          capture_output=True, text=True, timeout=120)


def plot_data():
    t = [0.005 * i for i in range(400)]
    com_y = [0.03 * math.sin(math.pi * x) for x in t]
    zmp_y = [0.1 if math.sin(math.pi * x) > 0 else -0.1 for x in t]
    gt = [0.01 * i for i in range(300)]
    searching = [x < 1.0 for x in gt]
    return {
        "format": "vgrasp.plot_data/1",
        "walking": {"generator": "preview", "swings": 4, "step_length_m": 0.1, "foot_lateral_m": 0.1,
                    "step_period_s": 0.5, "t_s": t, "com_x_m": [0.1 * x for x in t], "com_y_m": com_y,
                    "zmp_ref_x_m": [0.1 * x for x in t], "zmp_ref_y_m": zmp_y,
                    "zmp_of_com_x_m": [0.1 * x for x in t], "zmp_of_com_y_m": zmp_y,
                    "feet_m": [[0.1, -0.1], [0.2, 0.1]]},
        "gaze": {"lambda_per_s": 3.0, "t_s": gt,
                 "error_x": [None if s else 0.3 * math.exp(-3 * (x - 1)) for x, s in zip(gt, searching)],
                 "error_y": [None if s else -0.1 * math.exp(-3 * (x - 1)) for x, s in zip(gt, searching)],
                 "qd_pan_rad_s": [0.5 if s else -0.1 for s in searching], "qd_tilt_rad_s": [0.0] * len(gt),
                 "searching": searching},
        "pelvis": {"t_s": gt, "x_m": [0.3 * x for x in gt], "y_m": [0.0] * len(gt)},
        "object_estimate_m": [1.2, -0.1, 0.9],
    }


class PlotRun(unittest.TestCase):
    def test_draws_the_three_figures(self):
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "plot_data.json"), "w") as f:
                json.dump(plot_data(), f)
            r = run("plot-run", d)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(png_size(os.path.join(d, "walking.png")), (1000, 1000))
            self.assertEqual(png_size(os.path.join(d, "gaze.png")), (1000, 700))
            self.assertEqual(png_size(os.path.join(d, "pelvis_path.png")), (700, 700))
            self.assertFalse(os.path.exists(os.path.join(d, "robot_walking.png")), "no robot walking data, no plot")

    def test_draws_the_robots_walk_where_it_reported_one(self):
        with tempfile.TemporaryDirectory() as d:
            data = plot_data()
            t = [0.01 * i for i in range(300)]
            data["robot_walking"] = {"t_s": t, "com_ref_x_m": [0.1 * x for x in t], "com_ref_y_m": [0.0] * len(t),
                                     "zmp_ref_x_m": [0.1 * x for x in t], "zmp_ref_y_m": [0.05] * len(t),
                                     "zmp_x_m": [None if i < 10 else 0.1 * x for i, x in enumerate(t)],
                                     "zmp_y_m": [None if i < 10 else 0.04 for i in range(len(t))],
                                     "tilt_rad": [0.01] * len(t)}
            with open(os.path.join(d, "plot_data.json"), "w") as f:
                json.dump(data, f)
            r = run("plot-run", d)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(png_size(os.path.join(d, "robot_walking.png")), (1000, 1000))
            del data["robot_walking"]["zmp_y_m"]
            with open(os.path.join(d, "plot_data.json"), "w") as f:
                json.dump(data, f)
            r = run("plot-run", d)
            self.assertEqual(r.returncode, 1)
            self.assertIn("'zmp_y_m'", r.stderr)

    def test_a_missing_series_is_named_with_the_file(self):
        with tempfile.TemporaryDirectory() as d:
            data = plot_data()
            del data["gaze"]["qd_tilt_rad_s"]
            path = os.path.join(d, "plot_data.json")
            with open(path, "w") as f:
                json.dump(data, f)
            r = run("plot-run", d)
            self.assertEqual(r.returncode, 1)
            self.assertIn(path, r.stderr)
            self.assertIn("'qd_tilt_rad_s'", r.stderr)

    def test_series_of_different_lengths_are_refused(self):
        with tempfile.TemporaryDirectory() as d:
            data = plot_data()
            data["walking"]["com_y_m"] = data["walking"]["com_y_m"][:-1]
            with open(os.path.join(d, "plot_data.json"), "w") as f:
                json.dump(data, f)
            r = run("plot-run", d)
            self.assertEqual(r.returncode, 1)
            self.assertIn("'com_y_m' has 399 values, expected 400", r.stderr)

    def test_no_data_says_where_it_should_come_from(self):
        with tempfile.TemporaryDirectory() as d:
            r = run("plot-run", d)
            self.assertEqual(r.returncode, 1)
            self.assertIn("control_client --plots", r.stderr)


class PlotTrials(unittest.TestCase):
    def lines(self):
        out = []
        for k in range(6):
            for mode in ("single_step", "continuous"):
                out.append({"mode": mode, "placement": k, "distance_m": 0.5 + 0.4 * k, "bearing_deg": -40 + 16 * k,
                            "outcome": "grasped" if k != 3 else "collision", "feasible": k != 5})
        return out

    def test_draws_the_map(self):
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "trials.jsonl"), "w") as f:
                for line in self.lines():
                    f.write(json.dumps(line) + "\n")
            r = run("plot-trials", d)
            self.assertEqual(r.returncode, 0, r.stderr)
            w, h = png_size(os.path.join(d, "map.png"))
            self.assertEqual((w, h), (1300, 560))

    def test_a_line_without_its_outcome_is_named(self):
        with tempfile.TemporaryDirectory() as d:
            lines = self.lines()
            del lines[4]["outcome"]
            path = os.path.join(d, "trials.jsonl")
            with open(path, "w") as f:
                for line in lines:
                    f.write(json.dumps(line) + "\n")
            r = run("plot-trials", d)
            self.assertEqual(r.returncode, 1)
            self.assertIn(f"{path}:5: missing field 'outcome'", r.stderr)


class TrialsBudget(unittest.TestCase):
    LINES = [
        {"mode": "single_step", "placement": 0, "outcome": "grasped", "feasible": True, "detail": "box held"},
        {"mode": "single_step", "placement": 1, "outcome": "collision", "feasible": True,
         "detail": "the body walked into the table (pelvis 14.9 cm from its front edge)"},
        {"mode": "single_step", "placement": 2, "outcome": "unreachable", "feasible": True,
         "detail": "standing in front of the object at the stand point, but no grasp: unreachable"},
        {"mode": "single_step", "placement": 3, "outcome": "collision", "feasible": False, "detail": "arm link 5 hit the table"},
        {"mode": "continuous", "placement": 0, "outcome": "grasped", "feasible": True, "detail": "box held"},
        {"mode": "continuous", "placement": 1, "outcome": "lost_target", "feasible": True, "detail": "marker not found"},
        {"mode": "continuous", "placement": 2, "outcome": "unreachable", "feasible": True,
         "detail": "standing in front of the object at the stand point, 36.0 deg off its heading, and no turning step "
                   "left or possible (8 of 8 taken); no grasp: unreachable"},
    ]

    def write(self, d, lines, summary=None):
        with open(os.path.join(d, "trials.jsonl"), "w") as f:
            for line in lines:
                f.write(json.dumps(line) + "\n")
        with open(os.path.join(d, "summary.json"), "w") as f:
            json.dump(summary or {"seed": 7, "placements": 4, "physics": "kinematic"}, f)

    def test_counts_the_feasible_failures_by_cause_with_a_replay_each(self):
        with tempfile.TemporaryDirectory() as d:
            self.write(d, self.LINES)
            r = run("trials-budget", d)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("## single_step: 1 of 3 feasible placements grasped (seed 7, 4 placements)", r.stdout)
            self.assertIn("| body in the table | 1 | 33.3 % |", r.stdout)
            self.assertIn("| at the stand point, the arm cannot reach (IK) | 1 | 33.3 % |", r.stdout)
            self.assertNotIn("arm link", r.stdout.split("## continuous")[0].split("| **all**")[0])  # infeasible: not counted
            self.assertIn("| marker lost (search timed out) | 1 | 33.3 % |", r.stdout)
            self.assertIn("| at the stand point, turned away, no turning step left | 1 | 33.3 % |", r.stdout)
            self.assertIn("build/trials/sim_trials 4 --seed 7 --mode single_step --only 1 --verbose   # body in the table",
                          r.stdout)

    def test_a_line_without_its_mode_is_named(self):
        with tempfile.TemporaryDirectory() as d:
            lines = [dict(x) for x in self.LINES]
            del lines[2]["mode"]
            self.write(d, lines)
            r = run("trials-budget", d)
            self.assertEqual(r.returncode, 1)
            self.assertIn(f"{os.path.join(d, 'trials.jsonl')}:3: missing field 'mode'", r.stderr)


class FiguresTables(unittest.TestCase):
    DOC = "intro\n\n<!-- figures: walking_bench -->\nold table\n<!-- /figures -->\n\nafter\n"

    def run_tables(self, d, output):
        doc = os.path.join(d, "doc.md")
        with open(doc, "w") as f:
            f.write(self.DOC)
        folder = os.path.join(d, "figures-2030-01-02")
        os.makedirs(folder)
        with open(os.path.join(folder, "walking_bench.txt"), "w") as f:
            f.write(output)
        r = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "scripts", "figures-tables"), folder],
                           capture_output=True, text=True, timeout=60, env=dict(os.environ, VGRASP_FIGURES_DOC=doc))
        return r, open(doc).read()

    def test_the_block_becomes_the_table_of_the_output(self):
        with tempfile.TemporaryDirectory() as d:
            r, doc = self.run_tables(d, "walking benchmark: plan 15.80 s\n"
                                        "  preview (Kajita 2003, 1.6 s)     ticks  3161  per tick  0.401 us (incl. error bookkeeping)"
                                        "  reset    0.20 ms  ZMP rms 0.297 mm  max 1.587 mm\n")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("| preview control (Kajita 2003, 1.6 s look-ahead) | 0.297 mm | 1.587 mm | 0.40 µs |", doc)
            self.assertIn("(`scripts/figures walking_bench`, 2030-01-02)", doc)
            self.assertNotIn("old table", doc)
            self.assertTrue(doc.startswith("intro\n") and doc.endswith("after\n"))

    def test_an_output_it_cannot_read_is_named_and_the_document_kept(self):
        with tempfile.TemporaryDirectory() as d:
            r, doc = self.run_tables(d, "something else entirely\n")
            self.assertEqual(r.returncode, 1)
            self.assertIn("walking_bench.txt: no line like", r.stderr)
            self.assertEqual(doc, self.DOC)


if __name__ == "__main__":
    unittest.main()

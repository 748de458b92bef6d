"""Bad input on every sub-command and in every problem-file key: exit 2, one line, nothing written.

Each case runs the CLI in-process (``synth.cli.main``) inside an empty working
folder and asserts: exit status 2, exactly one line on stderr that names the
problem (a fragment of the expected message), nothing on stdout, no traceback
and no file created anywhere under the working folder (input files live in a
separate folder whose content is compared before and after).  A few cases run
as real subprocesses to check the console behaviour end to end.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from synth.cli import main

ROOT = Path(__file__).resolve().parents[1]
C3 = str(ROOT / "problems" / "c3.toml")
M20 = str(ROOT / "problems" / "design_z1281_M20.toml")
SUITE = str(ROOT / "benchmarks" / "suites" / "selftest.toml")
ACRO = str(ROOT / "problems" / "acrobot_c3.toml")
COEF = ["--plant-den", "1,1", "--controller-num", "1", "--controller-den", "1"]

# (id, argv, fragment of the one stderr line). "{tmp}" is the working folder, "{in}" the input folder
# (holding "afile.txt", a plain file, and "notdb.sqlite", a file that is not a database).
CLI_CASES = [
    # top level
    ("top-unknown-command", ["bogus"], "invalid choice: 'bogus'"),
    ("top-no-command", [], "required: COMMAND"),
    # margin
    ("margin-missing-file", ["margin", "{tmp}/none.toml"], "no such problem file"),
    ("margin-folder-as-file", ["margin", "{in}"], "cannot read problem file"),
    ("margin-nan-coefficient", ["margin", "--plant-num", "nan", *COEF], "NaN"),
    ("margin-inf-coefficient", ["margin", "--plant-num", "inf", *COEF], "NaN or infinite"),
    ("margin-complex-coefficient", ["margin", "--plant-num", "1+2j", *COEF], "complex coefficients"),
    ("margin-word-coefficient", ["margin", "--plant-num", "one", *COEF], "list of numbers"),
    ("margin-too-many-coefficients", ["margin", "--plant-num", "1", "--plant-den", ",".join(["1"] * 501),
                                      "--controller-num", "1", "--controller-den", "1"], "at most 500 are accepted"),
    ("margin-empty-coefficients", ["margin", "--plant-num", ",", *COEF], "is empty"),
    ("margin-improper-plant", ["margin", "--plant-num", "1,2,3", *COEF], "improper"),
    ("margin-L-inf", ["margin", "--plant-num", "1,0", "--plant-den", "1,1", "--controller-num", "2",
                      "--controller-den", "1"], "|L(inf)|"),
    ("margin-half-plant", ["margin", "--plant-num", "1"], "give both --plant-num and --plant-den"),
    ("margin-no-controller", ["margin", "--plant-num", "1", "--plant-den", "1,1"], "no controller"),
    ("margin-no-plant", ["margin"], "no plant"),
    ("margin-horizon-nan", ["margin", C3, "--horizon", "nan"], "argument --horizon: expected a finite number"),
    ("margin-horizon-zero", ["margin", C3, "--horizon", "0"], "argument --horizon: expected a number > 0"),
    ("margin-horizon-huge", ["margin", C3, "--horizon", "1e8"], "crossing delays"),
    ("margin-scale-nan", ["margin", C3, "--scale", "nan"], "argument --scale"),
    ("margin-scale-zero", ["margin", C3, "--scale", "0"], "--scale must be nonzero"),
    ("margin-delay-negative", ["margin", C3, "--delay=-1"], "argument --delay: expected a number >= 0"),
    ("margin-delay-inf", ["margin", C3, "--delay", "inf"], "argument --delay"),
    ("margin-out-missing-folder", ["margin", C3, "--out", "{tmp}/nope/m.json"], "does not exist"),
    ("margin-out-is-folder", ["margin", C3, "--out", "{in}"], "is a folder"),
    ("margin-out-under-file", ["margin", C3, "--out", "{in}/afile.txt/m.json"], "is not a folder"),
    ("margin-plot-unknown-format", ["margin", C3, "--plot", "{tmp}/n.png2"], "unknown figure format '.png2'"),
    ("margin-plot-missing-folder", ["margin", C3, "--plot", "{tmp}/nope/n.png"], "does not exist"),
    ("margin-unknown-flag", ["margin", "--nope"], "unrecognized arguments"),
    # hmax
    ("hmax-missing-z", ["hmax"], "--z"),
    ("hmax-z-nan", ["hmax", "--z", "nan"], "argument --z: expected a finite number"),
    ("hmax-z-zero", ["hmax", "--z", "0"], "argument --z: expected a number > 0"),
    ("hmax-z-word", ["hmax", "--z", "abc"], "argument --z: expected a number"),
    ("hmax-z-on-pole", ["hmax", "--z", "2.24"], "equals the pole p1"),
    ("hmax-z-between-poles", ["hmax", "--z", "3"], "between the poles"),
    ("hmax-level-zero", ["hmax", "--z", "1.281", "--level", "0"], "argument --level"),
    ("hmax-level-inf", ["hmax", "--z", "1.281", "--level", "inf"], "argument --level"),
    ("hmax-p1-nan", ["hmax", "--z", "1.281", "--p1", "nan"], "argument --p1"),
    ("hmax-p2-inf", ["hmax", "--z", "1.281", "--p2", "inf"], "argument --p2"),
    ("hmax-poles-swapped", ["hmax", "--z", "1.281", "--p1", "7"], "--p1 must be below --p2"),
    ("hmax-weight-unstable", ["hmax", "--z", "1.281", "--weight", "1,-2"], "unstable"),
    ("hmax-weight-pole-at-zero", ["hmax", "--z", "1.281", "--weight", "1,0"], "pole at s = 0"),
    ("hmax-weight-gain-zero", ["hmax", "--z", "1.281", "--weight", "1,2,0"], "gain k must not be zero"),
    ("hmax-weight-count", ["hmax", "--z", "1.281", "--weight", "1"], "--weight needs A,B or A,B,K"),
    ("hmax-weight-nan", ["hmax", "--z", "1.281", "--weight", "1,nan"], "--weight has NaN"),
    ("hmax-method", ["hmax", "--z", "1.281", "--method", "guess"], "argument --method: invalid choice"),
    ("hmax-optimize-order", ["hmax", "--z", "1.281", "--optimize-weight", "3"], "argument --optimize-weight"),
    ("hmax-out-missing-folder", ["hmax", "--z", "1.281", "--out", "{tmp}/nope/h.txt"], "does not exist"),
    # hmax-curve
    ("curve-p1-nan", ["hmax-curve", "--p1", "nan"], "argument --p1: expected a finite number"),
    ("curve-level-zero", ["hmax-curve", "--level", "0"], "argument --level: expected a number > 0"),
    ("curve-level-negative", ["hmax-curve", "--level=-1"], "argument --level"),
    ("curve-points-one", ["hmax-curve", "--points", "1"], "argument --points: expected an integer in [2, 100000]"),
    ("curve-points-huge", ["hmax-curve", "--points", "100000000"], "argument --points"),
    ("curve-points-word", ["hmax-curve", "--points", "many"], "argument --points: expected an integer"),
    ("curve-range-crosses-pole", ["hmax-curve", "--z-range", "1:3"], "crosses a pole"),
    ("curve-range-reversed", ["hmax-curve", "--z-range", "2:1"], "START < STOP"),
    ("curve-range-nan", ["hmax-curve", "--z-range", "nan:1"], "START < STOP"),
    ("curve-range-words", ["hmax-curve", "--z-range", "a:b"], "with numbers"),
    ("curve-range-shape", ["hmax-curve", "--z-range", "1"], "START:STOP"),
    ("curve-range-nonpositive", ["hmax-curve", "--z-range=-1:1"], "must be positive"),
    ("curve-range-between-poles", ["hmax-curve", "--z-range", "2.5:5"], "parity interlacing"),
    ("curve-plot-missing-folder", ["hmax-curve", "--plot", "{tmp}/nope/c.png"], "does not exist"),
    ("curve-plot-unknown-format", ["hmax-curve", "--plot", "{tmp}/c.xyz"], "unknown figure format '.xyz'"),
    ("curve-plot-no-extension", ["hmax-curve", "--plot", "{tmp}/curve"], "no file extension"),
    ("curve-plot-is-folder", ["hmax-curve", "--plot", "{in}"], "is a folder"),
    ("curve-out-missing-folder", ["hmax-curve", "--out", "{tmp}/nope/c.json"], "does not exist"),
    ("curve-plot-equals-out", ["hmax-curve", "--plot", "{tmp}/c.png", "--out", "{tmp}/c.png"], "same file"),
    # sensor
    ("sensor-range-off-link", ["sensor", "--lr-range", "0:5"], "leaves link 2"),
    ("sensor-range-negative", ["sensor", "--lr-range=-1:1"], "leaves link 2"),
    ("sensor-range-reversed", ["sensor", "--lr-range", "1:0"], "START < STOP"),
    ("sensor-points-one", ["sensor", "--points", "1"], "argument --points"),
    ("sensor-level-nan", ["sensor", "--level", "nan"], "argument --level"),
    ("sensor-plot-unknown-format", ["sensor", "--plot", "{tmp}/s.doc"], "unknown figure format '.doc'"),
    ("sensor-plot-missing-folder", ["sensor", "--plot", "{tmp}/nope/s.png"], "does not exist"),
    # reduce
    ("reduce-tau-nan", ["reduce", "--tau", "nan"], "argument --tau: expected a finite number"),
    ("reduce-tau-zero", ["reduce", "--tau", "0"], "argument --tau: expected a number > 0"),
    ("reduce-orders-huge", ["reduce", "--orders", "1:100000"], "every order must be 1 to 60"),
    ("reduce-orders-zero", ["reduce", "--orders", "0:2"], "every order must be 1 to 60"),
    ("reduce-orders-reversed", ["reduce", "--orders", "5:3"], "START must not exceed STOP"),
    ("reduce-orders-words", ["reduce", "--orders", "a,b"], "--orders must look like 1:13"),
    ("reduce-orders-empty", ["reduce", "--orders", ","], "--orders is empty"),
    ("reduce-band-zero", ["reduce", "--band", "0:5"], "frequencies must be positive"),
    ("reduce-band-reversed", ["reduce", "--band", "5:1"], "START < STOP"),
    ("reduce-dh-nan", ["reduce", "--dh", "nan"], "argument --dh"),
    ("reduce-h-negative", ["reduce", "--h=-1"], "argument --h"),
    ("reduce-level-inf", ["reduce", "--level", "inf"], "argument --level"),
    ("reduce-h-above-hmax", ["reduce", "--orders", "3", "--h", "1"], "is not below h_max = 0.177"),
    ("reduce-dh-above-hmax", ["reduce", "--orders", "3", "--dh", "0.5"], "--dh 0.5 s is not below h_max"),
    ("reduce-z-between-poles", ["reduce", "--z", "3"], "parity interlacing fails"),
    ("reduce-s-max-below-one", ["reduce", "--s-max", "0.5"], "argument --s-max: expected a number >= 1"),
    ("reduce-ko-zero", ["reduce", "--ko", "0"], "--ko must be nonzero"),
    ("reduce-z-nan", ["reduce", "--z", "nan"], "argument --z"),
    ("reduce-poles-swapped", ["reduce", "--p1", "7"], "--p1 must be below --p2"),
    ("reduce-method", ["reduce", "--method", "guess"], "argument --method: invalid choice"),
    ("reduce-plot-unknown-format", ["reduce", "--plot", "{tmp}/b.bmpx"], "unknown figure format"),
    ("reduce-out-missing-folder", ["reduce", "--out", "{tmp}/nope/r.txt"], "does not exist"),
    # reproduce
    ("reproduce-unknown-section", ["reproduce", "--out", "{tmp}/rep", "--sections", "nope"], "unknown report section"),
    ("reproduce-empty-sections", ["reproduce", "--out", "{tmp}/rep", "--sections", ","], "--sections is empty"),
    ("reproduce-out-is-file", ["reproduce", "--out", "{in}/afile.txt"], "is a file, expected a folder"),
    ("reproduce-out-under-file", ["reproduce", "--out", "{in}/afile.txt/rep"], "is a file, expected a folder"),
    # design (the cases its command handles today; its owner adds the rest)
    ("design-missing-file", ["design", "{tmp}/none.toml"], "no such problem file"),
    ("design-no-problem", ["design"], "required: problem"),
    ("design-order-word", ["design", M20, "--order", "x"], "argument --order"),
    ("design-starts-word", ["design", M20, "--starts", "x"], "argument --starts"),
    ("design-structure", ["design", M20, "--structure", "nope"], "argument --structure: invalid choice"),
    ("design-order-zero", ["design", M20, "--order", "0"], "order"),
    ("design-order-huge", ["design", M20, "--order", "1000"], "order"),
    ("design-starts-zero", ["design", M20, "--starts", "0"], "'starts' must be an integer"),
    ("design-bound-nan", ["design", M20, "--max-sensitivity", "nan"], "max_sensitivity"),
    ("design-seed-negative", ["design", M20, "--seed=-1"], "seed"),
    ("design-time-limit-nan", ["design", M20, "--time-limit", "nan"], "time_limit"),
    ("design-time-limit-negative", ["design", M20, "--time-limit=-1"], "time_limit"),
    ("design-not-strongly-stabilizable", ["design", "{in}/pip.toml"], "parity interlacing"),
    ("design-validation-sample-negative", ["design", M20, "--validation-sample=-1"], "argument --validation-sample"),
    ("design-validation-seed-word", ["design", M20, "--validation-seed", "x"], "argument --validation-seed"),
    ("design-validation-without-set", ["design", M20, "--validation-sample", "5"], "need a problem with a plant set"),
    # design: tuning goals
    ("design-ks-nan", ["design", M20, "--max-control-sensitivity", "nan"], "argument --max-control-sensitivity"),
    ("design-ks-zero", ["design", M20, "--max-control-sensitivity", "0"], "argument --max-control-sensitivity"),
    ("design-t-negative", ["design", M20, "--max-complementary-sensitivity=-1"],
     "argument --max-complementary-sensitivity"),
    ("design-rolloff-one-number", ["design", M20, "--rolloff", "100"], "expected FREQUENCY:GAIN"),
    ("design-rolloff-word", ["design", M20, "--rolloff", "100:x"], "argument --rolloff"),
    ("design-rolloff-zero-gain", ["design", M20, "--rolloff", "100:0"], "argument --rolloff"),
    ("design-controller-gain-inf", ["design", M20, "--max-controller-gain", "inf"], "argument --max-controller-gain"),
    ("design-bandwidth-zero", ["design", M20, "--max-controller-bandwidth", "0"],
     "argument --max-controller-bandwidth"),
    ("design-gain-margin-one", ["design", M20, "--min-gain-margin", "1"], "argument --min-gain-margin"),
    ("design-phase-margin-180", ["design", M20, "--min-phase-margin", "180"], "argument --min-phase-margin"),
    ("design-decay-rate-zero", ["design", M20, "--min-decay-rate", "0"], "argument --min-decay-rate"),
    ("design-decay-rate-nan", ["design", M20, "--min-decay-rate", "nan"], "argument --min-decay-rate"),
    ("design-damping-above-one", ["design", M20, "--min-damping", "1.5"], "argument --min-damping"),
    ("pareto-damping-zero", ["pareto", M20, "--min-damping", "0"], "argument --min-damping"),
    ("design-nominal-delay-negative", ["design", M20, "--nominal-delay=-1", "--min-phase-margin", "30"],
     "argument --nominal-delay"),
    ("design-nominal-delay-alone", ["design", M20, "--nominal-delay", "0.01"], "nominal_delay"),
    # pareto
    ("pareto-missing-file", ["pareto", "{tmp}/none.toml"], "no such problem file"),
    ("pareto-no-problem", ["pareto"], "required: problem"),
    ("pareto-bounds-words", ["pareto", C3, "--bounds", "abc"], "bounds must be START:STOP:COUNT"),
    ("pareto-bounds-nan", ["pareto", C3, "--bounds", "6:nan:3"], "bounds need 1 < START <= STOP"),
    ("pareto-order-word", ["pareto", C3, "--order", "x"], "argument --order"),
    ("pareto-structure", ["pareto", C3, "--structure", "nope"], "'structure' must be one of"),
    ("pareto-starts-zero", ["pareto", C3, "--starts", "0"], "'starts' must be an integer"),
    ("pareto-order-zero", ["pareto", C3, "--order", "0"], "controller order must be an integer in 1..12"),
    ("pareto-bounds-huge", ["pareto", C3, "--bounds", "6:40:1000000000"], "bounds"),
    ("pareto-seed-negative", ["pareto", C3, "--seed=-1"], "seed"),
    ("pareto-time-limit-nan", ["pareto", C3, "--time-limit", "nan"], "time_limit"),
    ("pareto-plot-missing-folder", ["pareto", C3, "--plot", "{tmp}/nope/front.png"], "does not exist"),
    ("pareto-not-strongly-stabilizable", ["pareto", "{in}/pip.toml"], "parity interlacing"),
    ("pareto-vary-no-equals", ["pareto", C3, "--vary", "max_sensitivity"], "--vary must look like KEY="),
    ("pareto-vary-unknown", ["pareto", C3, "--vary", "colour=1:2:3"], "unknown quantity 'colour'"),
    ("pareto-vary-words", ["pareto", C3, "--vary", "max_sensitivity=a:b:c"], "--vary max_sensitivity"),
    ("pareto-vary-zero", ["pareto", C3, "--vary", "max_control_sensitivity=0:10:3"], "0 < START <= STOP"),
    ("pareto-vary-twice", ["pareto", C3, "--vary", "max_sensitivity=6:8:2", "--vary", "max_sensitivity=9:10:2"],
     "give each quantity once"),
    ("pareto-vary-too-many", ["pareto", C3, "--vary", "max_sensitivity=6:40:100",
                              "--vary", "max_control_sensitivity=600:1e5:100"], "too many"),
    ("pareto-ks-word", ["pareto", C3, "--max-control-sensitivity", "x"], "argument --max-control-sensitivity"),
    # batch
    ("batch-missing-suite", ["batch", "{tmp}/none.toml", "--store", "{tmp}/runs.sqlite"], "not found"),
    ("batch-no-suite", ["batch"], "required: SUITE.toml"),
    ("batch-workers-word", ["batch", SUITE, "--store", "{tmp}/runs.sqlite", "--workers", "x"], "--workers must be an integer"),
    ("batch-workers-negative", ["batch", SUITE, "--store", "{tmp}/runs.sqlite", "--workers", "-1"], "--workers must be >= 0"),
    ("batch-dask-local-word", ["batch", SUITE, "--store", "{tmp}/runs.sqlite", "--dask-local", "x"], "--dask-local must be an integer"),
    ("batch-two-executors", ["batch", SUITE, "--scheduler", "tcp://x:1", "--dask-local", "1"], "not allowed with"),
    # results
    ("results-missing-store", ["results", "--store", "{tmp}/none.sqlite"], "not found"),
    ("results-not-a-database", ["results", "--store", "{in}/notdb.sqlite"], "not an SQLite database"),
    ("results-status", ["results", "--status", "bogus"], "argument --status: invalid choice"),
    ("results-two-formats", ["results", "--csv", "--json"], "not allowed with"),
    ("results-out-missing-folder", ["results", "--store", "{in}/notdb.sqlite", "--out", "{tmp}/no/r.json"],
     "does not exist"),
    # the shared output grammar and one name per bound (checked before any work)
    ("design-out-missing-folder", ["design", M20, "--out", "{tmp}/nope/d.json"], "does not exist"),
    ("pareto-out-is-folder", ["pareto", C3, "--out", "{tmp}"], "is a folder"),
    ("pareto-plot-unknown-format", ["pareto", C3, "--plot", "{tmp}/front.xyz"], "unknown figure format"),
    ("batch-out-missing-folder", ["batch", SUITE, "--store", "{tmp}/runs.sqlite", "--out", "{tmp}/no/s.json"],
     "does not exist"),
    ("limits-z-nan", ["limits", "--z", "nan"], "argument --z"),
    ("limits-max-sensitivity-below-one", ["limits", "--z", "1.281", "--max-sensitivity", "0.5"],
     "argument --max-sensitivity"),
    ("limits-control-bound-zero", ["limits", "--z", "1.281", "--max-control-sensitivity", "0"],
     "argument --max-control-sensitivity"),
    ("limits-out-missing-folder", ["limits", "--z", "1.281", "--out", "{tmp}/no/l.json"], "does not exist"),
    ("simulate-delay-negative", ["simulate", ACRO, "--delay=-1"], "argument --delay"),
    ("simulate-duration-inf", ["simulate", ACRO, "--duration", "inf"], "argument --duration"),
    ("simulate-seed-negative", ["simulate", ACRO, "--seed=-1"], "argument --seed"),
    ("simulate-plot-unknown-format", ["simulate", ACRO, "--plot", "{tmp}/s.xyz"], "unknown figure format"),
    ("simulate-out-missing-folder", ["simulate", ACRO, "--out", "{tmp}/no/s.json"], "does not exist"),
    ("reduce-max-sensitivity-below-one", ["reduce", "--max-sensitivity", "0.5"], "argument --max-sensitivity"),
]

BASE = 'name = "t"\n[plant]\nfamily = "paper"\nz = 1.281\n'
ACRO = 'name = "t"\n[plant]\nfamily = "acrobot"\nlr = 0.53\n'
RAT = 'name = "t"\n[plant]\nfamily = "rational"\n'
CTRL = "[controller]\nnum = [1]\nden = [1, 1]\n"

# (id, TOML text, fragment): every key of a problem file, run through `synth margin FILE`.
FILE_CASES = [
    ("file-not-toml", "this is = = not toml", "not valid TOML"),
    ("file-unknown-top-key", "colour = 1\n" + BASE, "unknown key 'colour'"),
    ("file-name-number", BASE.replace('"t"', "3"), "key 'name': expected a non-empty string"),
    ("file-name-empty", BASE.replace('"t"', '""'), "key 'name': expected a non-empty string"),
    ("file-description-number", "description = 1\n" + BASE, "key 'description': expected a string"),
    ("file-plant-missing", 'name = "t"\n', "missing table [plant]"),
    ("file-plant-not-table", 'plant = 1\n', "key 'plant': expected a table"),
    ("file-plant-family-missing", 'name = "t"\n[plant]\nz = 1.281\n', "key 'plant.family'"),
    ("file-plant-family-unknown", BASE.replace('"paper"', '"spaceship"'), "key 'plant.family'"),
    ("file-plant-family-number", BASE.replace('"paper"', "3"), "key 'plant.family'"),
    ("file-plant-unknown-key", BASE + "colour = 1\n", "unknown key 'plant.colour'"),
    ("file-plant-z-missing", 'name = "t"\n[plant]\nfamily = "paper"\n', "missing key 'plant.z'"),
    ("file-plant-z-string", BASE.replace("1.281", '"abc"'), "key 'plant.z': expected a number"),
    ("file-plant-z-bool", BASE.replace("1.281", "true"), "key 'plant.z': expected a number"),
    ("file-plant-z-nan", BASE.replace("1.281", "nan"), "key 'plant.z': expected a finite number"),
    ("file-plant-z-negative", BASE.replace("1.281", "-1.0"), "key 'plant.z': expected a positive number"),
    ("file-plant-z-on-pole", BASE.replace("1.281", "2.24"), "equals the pole p1"),
    ("file-plant-p1-string", BASE + 'p1 = "x"\n', "key 'plant.p1': expected a number"),
    ("file-plant-p2-inf", BASE + "p2 = inf\n", "key 'plant.p2': expected a finite number"),
    ("file-plant-ko-zero", BASE + "ko = 0\n", "key 'plant.ko': expected a nonzero number"),
    ("file-acrobot-lr-missing", 'name = "t"\n[plant]\nfamily = "acrobot"\n', "missing key 'plant.lr'"),
    ("file-acrobot-lr-string", ACRO.replace("0.53", '"x"'), "key 'plant.lr': expected a number"),
    ("file-acrobot-lr-off-link", ACRO.replace("0.53", "3.0"), "outside link 2"),
    ("file-acrobot-ko-refused", ACRO + "ko = 1\n", "unknown key 'plant.ko'"),
    ("file-acrobot-params-not-table", ACRO + "params = 1\n", "key 'plant.params': expected a table"),
    ("file-acrobot-params-negative", ACRO + "[plant.params]\nm1 = -1\n",
     "key 'plant.params.m1': expected a positive number"),
    ("file-acrobot-params-unknown", ACRO + "[plant.params]\nmass = 1\n", "unknown key 'plant.params.mass'"),
    ("file-rational-num-missing", RAT + "den = [1, 1]\n", "key 'plant.num': expected a non-empty list"),
    ("file-rational-num-empty", RAT + "num = []\nden = [1, 1]\n", "key 'plant.num': expected a non-empty list"),
    ("file-rational-num-string", RAT + 'num = [1, "a"]\nden = [1, 1]\n', "key 'plant.num': expected a list of numbers"),
    ("file-rational-den-nan", RAT + "num = [1]\nden = [1, nan]\n", "key 'plant.den': expected finite numbers"),
    ("file-rational-den-too-long", RAT + "num = [1]\nden = [" + ", ".join(["1"] * 501) + "]\n",
     "key 'plant.den': expected at most 500 coefficients"),
    ("file-rational-improper", RAT + "num = [1, 2, 3]\nden = [1, 1]\n", "improper"),
    ("file-rational-ko-zero", RAT + "num = [1]\nden = [1, 1]\nko = 0\n", "key 'plant.ko'"),
    ("file-controller-not-table", BASE.replace('name = "t"\n', 'name = "t"\ncontroller = 1\n'),
     "key 'controller': expected a table"),
    ("file-controller-unknown-key", BASE + CTRL + "colour = 1\n", "unknown key 'controller.colour'"),
    ("file-controller-num-string", BASE + '[controller]\nnum = "1"\nden = [1, 1]\n', "key 'controller.num'"),
    ("file-controller-den-missing", BASE + "[controller]\nnum = [1]\n", "key 'controller.den'"),
    ("file-controller-gain-string", BASE + CTRL + 'gain = "x"\n', "key 'controller.gain': expected a number"),
    ("file-controller-gain-zero", BASE + CTRL + "gain = 0\n", "key 'controller.gain': expected a nonzero number"),
    ("file-controller-factors-not-list", BASE + "[controller]\nnum_factors = 1\n",
     "key 'controller.num_factors': expected a list of polynomials"),
    ("file-controller-factor-string", BASE + "[controller]\nnum_factors = [[1, 'x']]\n",
     "key 'controller.num_factors[0]'"),
    ("file-controller-factor-empty", BASE + "[controller]\nden_factors = [[]]\n", "key 'controller.den_factors[0]'"),
    ("file-controller-both-forms", BASE + CTRL + "num_factors = [[1, 1]]\n", "either num/den or gain"),
    ("file-controller-scale-zero", BASE + CTRL + "scale = 0\n", "key 'controller.scale': expected a nonzero number"),
    ("file-controller-scale-nan", BASE + CTRL + "scale = nan\n", "key 'controller.scale': expected a finite number"),
    ("file-controller-name-number", BASE + CTRL + "name = 1\n", "key 'controller.name': expected a non-empty string"),
    ("file-controller-improper", BASE + "[controller]\nnum = [1, 2, 3]\nden = [1, 1]\n", "improper"),
    ("file-analysis-not-table", BASE.replace('name = "t"\n', 'name = "t"\nanalysis = 1\n'),
     "key 'analysis': expected a table"),
    ("file-analysis-unknown-key", BASE + CTRL + "[analysis]\ndepth = 1\n", "unknown key 'analysis.depth'"),
    ("file-analysis-horizon-negative", BASE + CTRL + "[analysis]\nhorizon = -1\n",
     "key 'analysis.horizon': expected a positive number"),
    ("file-analysis-horizon-string", BASE + CTRL + '[analysis]\nhorizon = "1"\n',
     "key 'analysis.horizon': expected a number"),
    ("file-analysis-horizon-huge", BASE + "[controller]\ngain = 0.6258\nnum_factors = [[1, 14.6], [1, 2.24], [1, 6.101]]\n"
     "den_factors = [[1, 1.281], [0.001, 1], [0.001, 1]]\n[analysis]\nhorizon = 1e8\n", "crossing delays"),
    ("file-design-not-table", BASE.replace('name = "t"\n', 'name = "t"\ndesign = 1\n'),
     "key 'design': expected a table"),
    ("file-reference-not-table", BASE.replace('name = "t"\n', 'name = "t"\nreference = 1\n'),
     "key 'reference': expected a table"),
    ("file-reference-list", BASE + CTRL + "[reference]\ndelay_margin = [1]\n",
     "key 'reference.delay_margin': expected a number or a string"),
    ("file-reference-bool", BASE + CTRL + "[reference]\nstable = true\n", "key 'reference.stable'"),
    ("file-reference-nan", BASE + CTRL + "[reference]\ndelay_margin = nan\n",
     "key 'reference.delay_margin': expected a finite number or a string"),
]

# [design] keys through `synth design FILE` that its command refuses cleanly today.
DESIGN_FILE_CASES = [
    ("design-file-unknown-key", BASE + "[design]\ncolour = 1\n", "unknown design setting(s) 'colour'"),
    ("design-file-not-table", BASE.replace('name = "t"\n', 'name = "t"\ndesign = 1\n'), "key 'design'"),
    ("design-goals-unknown-key", BASE + "[design.goals]\ncolour = 1\n", "unknown goal(s) 'colour'"),
    ("design-goals-not-table", BASE + "[design]\ngoals = 1\n", "'goals' must be a sequence of goals"),
    ("design-goals-ks-string", BASE + '[design.goals]\nmax_control_sensitivity = "big"\n',
     "goal MaxControlSensitivity: 'limit' must be a finite number"),
    ("design-goals-s-negative", BASE + "[design.goals]\nmax_sensitivity = -1\n", "goal MaxSensitivity"),
    ("design-goals-t-nan", BASE + "[design.goals]\nmax_complementary_sensitivity = nan\n",
     "goal MaxComplementarySensitivity"),
    ("design-goals-gain-zero", BASE + "[design.goals]\nmax_controller_gain = 0\n", "goal MaxControllerGain"),
    ("design-goals-bandwidth-bool", BASE + "[design.goals]\nmax_controller_bandwidth = true\n",
     "goal MaxControllerBandwidth"),
    ("design-goals-rolloff-number", BASE + "[design.goals]\nrolloff = 100\n", "goal RollOff"),
    ("design-goals-rolloff-missing-gain", BASE + "[design.goals]\nrolloff = { frequency = 100 }\n", "goal RollOff"),
    ("design-goals-rolloff-negative", BASE + "[design.goals]\nrolloff = { frequency = -1, gain = 0.5 }\n",
     "goal RollOff: 'frequency'"),
    ("design-goals-gm-below-one", BASE + "[design.goals]\nmin_gain_margin = 0.5\n", "goal MinGainMargin"),
    ("design-goals-pm-huge", BASE + "[design.goals]\nmin_phase_margin = 200\n", "goal MinPhaseMargin"),
    ("design-goals-delay-negative", BASE + "[design.goals]\nmin_phase_margin = 30\nnominal_delay = -1\n",
     "goal MinPhaseMargin: 'delay'"),
    ("design-goals-decay-negative", BASE + "[design.goals]\nmin_decay_rate = -1\n", "goal MinDecayRate: 'rate'"),
    ("design-goals-decay-string", BASE + '[design.goals]\nmin_decay_rate = "fast"\n', "goal MinDecayRate: 'rate'"),
    ("design-goals-damping-above-one", BASE + "[design.goals]\nmin_damping = 2\n", "goal MinDamping: 'zeta'"),
    ("design-goals-damping-bool", BASE + "[design.goals]\nmin_damping = true\n", "goal MinDamping: 'zeta'"),
    ("design-goals-delay-alone", BASE + "[design.goals]\nnominal_delay = 0.1\n", "goal nominal_delay"),
    ("design-goals-weighted-signal", BASE + '[design.goals]\nweighted = [{ signal = "Q" }]\n',
     "goal WeightedBound: 'signal'"),
    ("design-goals-weighted-unstable", BASE + '[design.goals]\nweighted = [{ signal = "S", num = [1], den = [1, -1] }]\n',
     "goal WeightedBound: 'den' must be a Hurwitz"),
    ("design-goals-weighted-improper", BASE + '[design.goals]\nweighted = [{ signal = "S", num = [1, 1], den = [1] }]\n',
     "goal WeightedBound: 'num'"),
    ("design-goals-weighted-unknown", BASE + '[design.goals]\nweighted = [{ signal = "S", gain = 2 }]\n',
     "goal WeightedBound"),
    ("design-goals-weighted-words", BASE + '[design.goals]\nweighted = [{ signal = "S", num = ["a"] }]\n',
     "goal WeightedBound: 'num[0]'"),
]


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(folder.rglob("*"))}


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """An empty working folder (the cwd) and a separate folder of input files."""
    work, inputs = tmp_path / "work", tmp_path / "inputs"
    work.mkdir()
    inputs.mkdir()
    (inputs / "afile.txt").write_text("not a folder\n")
    (inputs / "notdb.sqlite").write_text("this is not an SQLite database\n" * 20)
    # (s - 2) / ((s - 1)(s - 3)(s + 4)): one real unstable pole (3) between the real zeros 2 and infinity
    (inputs / "pip.toml").write_text('[plant]\nfamily = "rational"\nnum = [1, -2]\nden = [1, 0, -13, 12]\n')
    monkeypatch.chdir(work)
    return work, inputs


def _expand(argv, work: Path, inputs: Path) -> list[str]:
    return [a.replace("{tmp}", str(work)).replace("{in}", str(inputs)) for a in argv]


def run_in_process(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # pragma: no cover - main returns the status itself
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_refused(code, out, err, fragment, work: Path, inputs: Path, inputs_before: dict) -> None:
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1, err
    assert fragment in lines[0], lines[0]
    assert "Traceback" not in err
    assert out == ""
    assert _files(work) == {}, "something was written"
    assert _files(inputs) == inputs_before, "an input was modified"


@pytest.mark.parametrize("argv, fragment", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_cli_bad_input(argv, fragment, workdir, capsys):
    work, inputs = workdir
    before = _files(inputs)
    code, out, err = run_in_process(_expand(argv, work, inputs), capsys)
    assert_refused(code, out, err, fragment, work, inputs, before)


@pytest.mark.parametrize("text, fragment", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_problem_file_bad_key(text, fragment, workdir, capsys):
    work, inputs = workdir
    path = inputs / "bad.toml"
    path.write_text(text)
    before = _files(inputs)
    code, out, err = run_in_process(["margin", str(path)], capsys)
    assert_refused(code, out, err, fragment, work, inputs, before)
    assert str(path) in err  # the message names the file


@pytest.mark.parametrize("text, fragment", [c[1:] for c in DESIGN_FILE_CASES], ids=[c[0] for c in DESIGN_FILE_CASES])
def test_design_file_bad_key(text, fragment, workdir, capsys):
    work, inputs = workdir
    path = inputs / "bad.toml"
    path.write_text(text)
    before = _files(inputs)
    code, out, err = run_in_process(["design", str(path)], capsys)
    assert_refused(code, out, err, fragment, work, inputs, before)


SUBPROCESS_CASES = [
    (["margin", "--plant-num", "1+2j", *COEF], "complex coefficients"),
    (["hmax-curve", "--p1", "nan"], "argument --p1"),
    (["hmax-curve", "--points", "5", "--plot", "curve.xyz"], "unknown figure format"),
    (["reduce", "--tau", "nan"], "argument --tau"),
    (["bogus"], "invalid choice"),
]


@pytest.mark.parametrize("argv, fragment", SUBPROCESS_CASES, ids=[" ".join(c[0][:3]) for c in SUBPROCESS_CASES])
def test_console_bad_input(argv, fragment, tmp_path):
    import os

    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "synth.cli", *argv], check=False, capture_output=True, text=True,
                       cwd=tmp_path, env=env, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and fragment in lines[0], r.stderr
    assert r.stdout == "" and list(tmp_path.iterdir()) == []


def test_table_covers_every_command():
    """Every case has its own id and every sub-command is covered."""
    ids = [c[0] for c in CLI_CASES + FILE_CASES + DESIGN_FILE_CASES]
    assert len(ids) == len(set(ids))
    commands = {c[1][0] for c in CLI_CASES if c[1]}
    assert {"margin", "hmax", "hmax-curve", "sensor", "reduce", "design", "pareto", "batch", "results",
            "reproduce", "limits", "simulate"} <= commands


def test_exit_statuses_of_errors(monkeypatch, capsys):
    """InfeasibleError exits 3 and any other SynthError 2, each as one line."""
    from synth.cli import margin
    from synth.errors import InfeasibleError, SolverError

    def infeasible(args):
        raise InfeasibleError("bound 5 is below the Nevanlinna-Pick floor 5.62")

    def solver(args):
        raise SolverError("the solver failed")

    for func, status, text in ((infeasible, 3, "Nevanlinna-Pick"), (solver, 2, "solver failed")):
        monkeypatch.setattr(margin, "run", func)
        assert main(["margin", C3]) == status
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and text in err


@pytest.mark.parametrize("command", ["margin", "hmax", "hmax-curve", "sensor", "reduce", "design", "pareto",
                                     "simulate", "batch", "results", "limits", "reproduce"])
def test_help_lists_exit_statuses_and_shared_options(command, capsys):
    """Every command's --help states the exit statuses and has the shared --json/--quiet/--out options."""
    assert main([command, "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "exit status: 0 ok; 1 finished but unverified or partial" in text and "3 infeasible" in text
    for flag in ("--quiet", "--out"):
        assert flag in text
    if command != "reproduce":
        assert "--json" in text


def test_reduce_s_max_is_a_hidden_alias_of_max_sensitivity():
    from synth.cli import build_parser

    parser = build_parser("reduce")
    assert parser.parse_args(["reduce", "--s-max", "7"]).max_sensitivity == 7.0
    assert parser.parse_args(["reduce", "--max-sensitivity", "8"]).max_sensitivity == 8.0
    assert parser.parse_args(["reduce"]).max_sensitivity == 100.0

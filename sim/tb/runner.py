"""The one build-and-run entry of every cocotb testbench in sim/tb, on Icarus and Verilator.

    run(simulator, toplevel, sources, module, name=..., parameters=..., testcases=..., env=...)

builds `toplevel` from `sources` (paths relative to the repository root, or absolute) with the
simulator's flag set below (plus `build_args`, only where a testbench needs more, with the
reason written at the call), in its own directory build/sim/<name>-<simulator> (parallel-safe
under pytest -n), runs the cocotb tests `testcases` (all of them if None) of the Python module
`module` (the testbench's own `__name__`, e.g. "tb.soc_ctrl.test_soc_ctrl") and fails the
calling pytest test unless every one of them ran and passed. The simulator process imports
`module`, `psdrx` and `tb.*` from the pytest process's sys.path (pytest.ini `pythonpath`).
"""
from pathlib import Path

from cocotb_tools.check_results import get_results
from cocotb_tools.runner import get_runner

ROOT = Path(__file__).resolve().parents[2]

SIMULATORS = ("icarus", "verilator")
TIMESCALE = ("1ns", "1ps")

# Icarus: the language the RTL is written in (cocotb's runner passes -g2012 first; the later
# -g2005 wins), so a SystemVerilog construct in the RTL or a testbench top fails the build.
ICARUS_ARGS = ["-g2005"]

# Verilator:
# --x-assign / --x-initial unique: X assignments and uninitialised state are not optimised
#   into whatever constant suits the optimiser (every register the RTL relies on is reset);
# --output-split 0: the PyPI wheel's verilated.mk leaves CFG_CXXFLAGS_PCH_I empty, so the
#   split build with a precompiled header fails: build the model unsplit.
VERILATOR_ARGS = ["--x-assign", "unique", "--x-initial", "unique", "--output-split", "0"]

BUILD_ARGS = {"icarus": ICARUS_ARGS, "verilator": VERILATOR_ARGS}

# the folders of hdl/ that make up the PL (rtl(*PL): every module of psdrx_top)
PL = ("soc", "adc", "tone", "gold", "common")


def rtl(*folders):
    """Every Verilog file under the given folders of hdl/ (sub-folders included), sorted, as
    paths relative to the repository root: rtl("soc", "tone") = hdl/soc/**, hdl/tone/**."""
    return sorted(str(p.relative_to(ROOT)) for d in folders for p in (ROOT / "hdl" / d).rglob("*.v"))


def run(simulator, toplevel, sources, module, *, name, parameters=None, testcases=None,
        env=None, build_args=()):
    """Build and run one testbench configuration; see the module docstring."""
    if simulator not in BUILD_ARGS:
        raise ValueError(f"simulator {simulator!r}: expected one of {', '.join(SIMULATORS)}")
    if isinstance(testcases, str):
        testcases = [testcases]
    build_dir = ROOT / "build" / "sim" / f"{name}-{simulator}"
    parameters = dict(parameters or {})
    runner = get_runner(simulator)
    runner.build(
        sources=[ROOT / s for s in sources],
        hdl_toplevel=toplevel,
        build_dir=build_dir,
        parameters=parameters,
        build_args=BUILD_ARGS[simulator] + list(build_args),
        always=True,
        timescale=TIMESCALE,
    )
    tag = "-".join(testcases)[:60] if testcases else "all"
    xml = runner.test(
        test_module=module,
        hdl_toplevel=toplevel,
        build_dir=build_dir,
        test_dir=build_dir,
        parameters=parameters,
        extra_env={k: str(v) for k, v in (env or {}).items()},
        testcase=testcases,
        results_xml=str(build_dir / f"results-{tag}.xml"),
        timescale=TIMESCALE,
    )
    num_tests, num_failed = get_results(Path(xml))
    want = len(testcases) if testcases else None
    assert num_tests > 0, f"no cocotb test ran for {toplevel} on {simulator}"
    assert want is None or num_tests == want, \
        f"{num_tests} of the {want} cocotb tests {testcases} ran ({toplevel}, {simulator})"
    assert num_failed == 0, \
        f"{num_failed} of {num_tests} cocotb tests failed ({toplevel}, {simulator}); log in {build_dir}"

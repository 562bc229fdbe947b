"""benchmarks/compile.py's two derivative paths: the libraries of the assembled derivatives (the
package's) and of nlpsol's AD of the whole MX graph hold what IPOPT loads and give the same values."""

from __future__ import annotations

import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ernie_rws import codegen
from ernie_rws.config import ProblemConfig
from ernie_rws.dynamics import build_dynamics
from ernie_rws.model import model_of
from ernie_rws.transcription import contact_implicit as problem

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import compile as bench  # noqa: E402


@pytest.mark.slow  # the AD library alone takes about 30 s of one core to compile; the assembled one is in the
# fast tier through tests/test_solver.py (compiled and VM iterates alike)
@pytest.mark.skipif(codegen.compiler() is None, reason="needs a C compiler")
def test_both_libraries_load_in_ipopt_and_agree(tmp_path):
    cfg = ProblemConfig(robot="wheel", added_mass=10.0, speed=0.18, N=4)
    robot = model_of(cfg)
    tr = problem.build_transcription(cfg, robot, build_dynamics(robot, None))
    assert "derivatives" not in bench.bare(tr.nlp) and set(bench.bare(tr.nlp)) == {"x", "p", "f", "g"}
    rng = np.random.default_rng(0)
    x = np.clip(rng.uniform(-1.0, 1.0, tr.lbx.shape[0]), tr.lbx, tr.ubx)
    p, lam = tr.parameters(1e-2), rng.standard_normal(tr.lbg.shape[0])
    values = {}
    for path, nlp in (("assembled", tr.nlp), ("AD", bench.bare(tr.nlp))):
        folder = tmp_path / path
        folder.mkdir()
        source = codegen.generate_source(nlp, folder)
        lib = folder / "nlp.so"
        bench._compile_seconds(codegen.compiler(), source, ("-O0", "-fPIC", "-shared"), lib)
        solver = ca.nlpsol(path, "ipopt", str(lib), {"print_time": False, "ipopt.print_level": 0})
        values[path] = [np.asarray(ca.densify(v)) for v in (
            *solver.get_function("nlp_jac_g")(x, p), solver.get_function("nlp_hess_l")(x, p, 0.5, lam),
            *solver.get_function("nlp_grad_f")(x, p))]
    for a, b in zip(values["assembled"], values["AD"]):
        assert a.shape == b.shape
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b)))
    assert np.max(np.abs(values["assembled"][1])) > 0.0


@pytest.mark.slow  # four compiles, two of them of AD's larger C
@pytest.mark.skipif(codegen.compiler() is None, reason="needs a C compiler")
def test_the_benchmark_s_elastic_rows_show_the_assembled_elastic_library_smaller_than_ad_s(tmp_path):
    rows = bench.bench("point-mass", 6, False, ["-O0"], tmp_path, elastic=True)
    elastic = {r["derivatives"]: r for r in rows if r["form"] == "contact-implicit elastic"}
    assert set(elastic) == {"assembled", "AD"}
    assert 0.0 < elastic["assembled"]["C MB"] < elastic["AD"]["C MB"]
    assert all(r["cc -O0 s"] > 0.0 for r in rows)

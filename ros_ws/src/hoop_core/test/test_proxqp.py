"""hoop_core.proxqp loads proxsuite's portable build (the same answer in every process),
and refuses to run on a vector build that was imported first."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from hoop_core.proxqp import PORTABLE_BUILD, proxqp


def test_the_portable_build_is_loaded_and_solves_a_box_qp() -> None:
    assert sys.modules["proxsuite"]._submodule.__name__ == PORTABLE_BUILD
    n = 3
    qp = proxqp.dense.QP(n, 0, 0, True)
    qp.init(np.eye(n), np.array([-2.0, 0.5, 0.0]), None, None, None, None, None,
            -np.ones(n), np.ones(n))
    qp.solve()
    assert qp.results.info.status == proxqp.PROXQP_SOLVED
    assert np.allclose(qp.results.x, [1.0, -0.5, 0.0], atol=1e-8)  # the box's nearest point


def test_a_vector_build_imported_first_is_refused_naming_it() -> None:
    code = "import proxsuite\nimport hoop_core.proxqp\n"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120)
    probe = subprocess.run([sys.executable, "-c", "import proxsuite; "
                            "print(proxsuite._submodule.__name__)"],
                           capture_output=True, text=True, timeout=120)
    if probe.stdout.strip() == PORTABLE_BUILD:  # a CPU without AVX2: nothing to refuse
        assert result.returncode == 0, result.stderr
        return
    assert result.returncode != 0
    assert "ImportError" in result.stderr and probe.stdout.strip() in result.stderr

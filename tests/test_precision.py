"""float32 against float64 on the same short settling-disc case. The precision is process-wide in
JAX (jax_enable_x64), so each precision runs in its own subprocess (the tests run in float64)."""

import json
import subprocess
import sys

import numpy as np

SCRIPT = r"""
import json, sys
import jax
jax.config.update("jax_enable_x64", sys.argv[1] == "float64")
import numpy as np
from jsph.cases.box import build_box
from jsph.config import Numerics
from jsph.step import make_rollout, make_stepper
walls = {s: "wall" for s in ("left", "right", "bottom", "top")}
case = build_box("f32", 3.0, 4.0, 1 / 6, 39.1, walls, gravity=(0.0, -1.0),
                 bodies=({"shape": "disc", "center": (1.5, 2.5), "radius": 0.5, "V": 100.0,
                          "D": 1.25},))
num = Numerics(cg_precond=sys.argv[2], count_cg=True)
st = make_stepper(case, num)
nb = st.allocate()
s0 = st.init(case.params, nb)
(s, _), d = jax.jit(make_rollout(st, 12, checkpoint=False))(s0, nb, case.params)
print(json.dumps({"dtype": str(s.r.dtype), "u_y": np.asarray(d.body_u)[:, 0, 1].tolist(),
                  "y": float(s.body_x[0, 1]), "its": np.asarray(d.cg_iterations).tolist(),
                  "res": np.asarray(d.cg_residual).tolist()}))
"""


def _run(precision, precond):
    out = subprocess.run([sys.executable, "-c", SCRIPT, precision, precond], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_float32_follows_float64_on_a_settling_disc_at_equal_cg_iterations():
    """12 steps of a disc (D 1.25) settling from rest, multigrid-preconditioned CG to 1e-6.
    Measured: the body velocity differs by 4e-7 relative, CG takes the same iterations (9, 8,
    7, 6, ... in both), the float32 true residual ends at 1.7e-6. Asserted: velocity within
    1e-4 relative (the float32 rounding, 6e-8 per operation, amplified over 12 steps, and 30x
    below the 0.3 % the issue allows at t = 30), iterations at most 1.3x float64's (the issue's
    bound), and every float32 residual below 100 cg_tol (what the runner accepts)."""
    a, b = _run("float64", "multigrid"), _run("float32", "multigrid")
    assert a["dtype"] == "float64" and b["dtype"] == "float32"
    ua, ub = np.asarray(a["u_y"]), np.asarray(b["u_y"])
    assert np.max(np.abs(ua)) > 0.05  # the disc does move
    assert np.max(np.abs(ub - ua)) <= 1e-4 * np.max(np.abs(ua)), (ua, ub)
    assert sum(b["its"]) <= 1.3 * sum(a["its"]), (a["its"], b["its"])
    assert max(b["res"]) <= 100 * 1e-6, b["res"]

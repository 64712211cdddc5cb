"""The force pass with Green-Kubo's virial (mode 2) against the plain one (mode 0).

A trial, not kept: the random part of the total-virial rows summed as
``f^R (x) r`` in registers (``random_in_registers.patch``) instead of the
shipped ``s_R r (x) r`` sums and ``n^R (x) r`` added to the row in memory.
Each build in its own process, alternating, 8 times (2 Numba threads)::

    git worktree add /tmp/base 03c0e5d     # and /tmp/trial with the patch
    for k in 1 2 3 4 5 6 7 8; do
      PYTHONPATH=/tmp/base/src python force_pass_modes.py
      PYTHONPATH=/tmp/trial/src python force_pass_modes.py
    done

A 20 x 20 box of the paper fluid (10 000 particles, dt = 1e-4), the
fastest of 40 rounds of 10 calls of each mode on one state. Output:
``force_pass_modes_2threads.log`` (build, run, JSON).
"""

import json
import sys
import time
from pathlib import Path

import numba
import numpy as np

from vrheo.physics.sdpd import compute_sdpd_forces

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_stress import make_sim  # noqa: E402

sim = make_sim(20.0)
sim.run(20)
st, nl = sim.state, sim.nlist
pp = sim.pair_params()
nrows = nl.block_arrays[2].shape[0] - 1
vir = np.zeros((nrows, 18))
z3, o3 = np.zeros(3), np.ones(3, dtype=np.int64)


def forces(mode):
    compute_sdpd_forces(
        st.pos,
        st.vel,
        st.d,
        st.P,
        st.inv_d,
        st.inv_sqrt_d,
        st.tag,
        st.frozen,
        nl.start,
        nl.nbrs,
        *nl.block_arrays,
        nl.blocks.scatter_f,
        sim.L,
        st.dim,
        sim.le_offset,
        sim.le_dv,
        pp,
        st.force,
        mode,
        vir if mode else sim._no_virial,
        z3,
        z3,
        z3,
        o3,
        sim._no_bins,
    )


forces(0)
forces(2)
best = {0: 1e9, 2: 1e9}
for _ in range(40):
    for m in (0, 2):
        t0 = time.perf_counter()
        for _ in range(10):
            forces(m)
        best[m] = min(best[m], (time.perf_counter() - t0) / 10)
print(
    json.dumps(
        {
            "threads": numba.get_num_threads(),
            "mode0_us": best[0] * 1e6,
            "mode2_us": best[2] * 1e6,
            "excess": best[2] / best[0] - 1,
        }
    )
)

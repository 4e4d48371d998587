"""jsph.allocator: with ``JSPH_KEEP_BUFFERS=1`` (``import jsph`` then calls keep_large_buffers) a
freed large buffer is reused by the next allocation of its size, without new page faults; by
default glibc's malloc is left as it is (each such buffer mmap-ed and faulted in afresh)."""

import json
import os
import platform
import subprocess
import sys

import pytest

PROBE = """
import json, resource
import numpy as np
import jsph
faults = []
for _ in range(4):  # a 64 MiB buffer, above glibc's largest default mmap threshold (32 MiB)
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    a = np.ones(8 * 2**20)
    del a
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
print(json.dumps({"tuned": jsph.ALLOCATOR_TUNED, "faults": faults}))
"""


def _probe(keep):
    env = {k: v for k, v in os.environ.items() if k != "JSPH_KEEP_BUFFERS"}
    if keep:
        env["JSPH_KEEP_BUFFERS"] = "1"
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                         check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_large_freed_buffers_are_reused_without_page_faults():
    kept, system = _probe(True), _probe(False)
    assert kept["tuned"] is True and system["tuned"] is False
    first = system["faults"][0]
    assert first > 100, system  # the buffer's pages are really faulted in (measured: 544)
    # glibc's defaults: every allocation of the buffer faults its pages in again
    assert min(system["faults"][1:]) > 0.5 * first, system
    # kept: the first allocation faults as before, the later ones reuse it (measured: 0)
    assert max(kept["faults"][1:]) < 0.1 * kept["faults"][0], kept

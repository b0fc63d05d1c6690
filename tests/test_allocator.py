"""f2c_core.allocator.keep_freed_memory: big buffers freed and allocated again stop page-faulting."""
from __future__ import annotations

import subprocess
import sys

SCRIPT = r"""
import resource, sys, torch
from f2c_core.allocator import keep_freed_memory

def faults(n=30):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(n):
        torch.empty(2_000_000).fill_(1.0)          # 8 MB, freed at once (what a training step does)
    return (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0) / n

before = faults()
ok = keep_freed_memory()
faults(3)                                          # the heap grows once
after = faults()
print(before, after, ok, keep_freed_memory())
"""


def test_keep_freed_memory_stops_the_page_faults_of_reused_buffers():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120, check=True)
    before, after, ok, again = out.stdout.split()
    assert ok == "True" and again == "True"         # glibc (this project's Linux) accepts the settings, idempotent
    assert float(before) > 100                      # fresh pages on every 8 MB allocation without it
    assert float(after) < 0.05 * float(before)

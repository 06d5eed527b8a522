"""Table of the peer benchmarks with ratios to Pinocchio's ABA (medians of the repetitions).

Both the wall time and the process CPU time are shown; on a loaded machine the CPU time is the
figure to quote (the wall time includes preemptions), and the ratios use it."""

import json
import sys

data = json.load(open(sys.argv[1]))
aggr = [b for b in data["benchmarks"] if b.get("aggregate_name") == "median"]
real = {b["run_name"]: b["real_time"] for b in aggr}
cpu = {b["run_name"]: b["cpu_time"] for b in aggr}
unit = {b["run_name"]: b["time_unit"] for b in aggr}
ref = cpu.get("BM_pinocchio_aba_rigid_equivalent")
print(f"{'benchmark':52s} {'wall':>10s} {'CPU':>10s}  {'CPU / Pinocchio ABA':>19s}")
for name in cpu:
    ratio = f"{cpu[name] / ref:19.2f}" if ref else ""
    print(f"{name:52s} {real[name]:8.1f}{unit[name]:2s} {cpu[name]:8.1f}{unit[name]:2s}{ratio}")
ctx = data["context"]
print(
    f"\n{ctx.get('host_name', '')}: {ctx.get('num_cpus')} CPUs at {ctx.get('mhz_per_cpu')} MHz, load {ctx.get('load_avg')}"
)

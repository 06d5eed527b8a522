"""Table of the peer benchmarks with ratios to Pinocchio's ABA (medians of the repetitions)."""

import json
import sys

data = json.load(open(sys.argv[1]))
med = {b["run_name"]: b["real_time"] for b in data["benchmarks"] if b.get("aggregate_name") == "median"}
unit = {b["run_name"]: b["time_unit"] for b in data["benchmarks"] if b.get("aggregate_name") == "median"}
ref = med.get("BM_pinocchio_aba_rigid_equivalent")
print(f"{'benchmark':50s} {'median':>12s}  {'/ Pinocchio ABA':>15s}")
for name, t in med.items():
    ratio = f"{t / ref:15.2f}" if ref else ""
    print(f"{name:50s} {t:10.1f} {unit[name]:2s}{ratio}")
ctx = data["context"]
print(
    f"\n{ctx.get('host_name', '')}: {ctx.get('num_cpus')} CPUs at {ctx.get('mhz_per_cpu')} MHz, load {ctx.get('load_avg')}"
)

"""Print the table of docs/divergence.md: every backstepping paper run with the literal fault
term, without it, and with the shipped fix, at nominal/true = 0.7 and 1.0, at the paper
scenarios' T = 0.01 s, per-step current noise and Eq. 24 on. Other settings:
docs/sensitivity_study.py. A capsize (roll or pitch past ±60°) is flagged, not stopped, so
that each divergence time is the law's own; a cell says when the vehicle capsized."""

import numpy as np

import auvftc

DOF = ["x", "y", "z", "roll", "pitch", "yaw"]


def main() -> None:
    print("| run | nominal/true | literal (Eq. 19c/20d) | off (Γ3 = 0) | applied_bound (fix) |")
    print("|---|---|---|---|---|")
    for name in auvftc.PAPER_SCENARIOS:
        sc = auvftc.paper_scenario(name)
        if sc.controller.KIND != "backstepping":
            continue
        for unc in (0.7, 1.0):
            cells = []
            for fc in ("literal", "off", "applied_bound"):
                ctrl = sc.controller.replace(fault_compensation=fc)
                flag = sc.attitude_limits.replace(stop=False)
                r = auvftc.simulate(sc.replace(controller=ctrl, uncertainty=unc,
                                               attitude_limits=flag), log=False)
                m = r.summary
                cap = m["capsize_time"]
                capsized = f", capsized at {cap:.2f} s" if np.isfinite(cap) else ""
                if r.status != "finished":
                    cells.append(f"diverged at {r.status_info['t']:.2f} s{capsized}")
                    continue
                ratio = np.array(m["max_abs_z1_after"]) / np.array(m["region"])
                i = int(np.argmax(ratio))
                dof = DOF[i] if sc.n_dof == 6 else "yaw"
                state = "in region" if m["in_region_after"] else "**out**"
                cells.append(f"{state} (max {dof} {m['max_abs_z1_after'][i]:.3g}{capsized})")
            print(f"| {name} | {unc} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

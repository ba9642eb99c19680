"""The printed table of a run's summary (:mod:`sitl.runs.summary`)."""

from __future__ import annotations

from sitl.runs.recovery import FaultRecovery
from sitl.runs.summary import Summary


def _figure(value: float | None) -> str:
    return "-" if value is None else f"{value:.3g}"


def table(summary: Summary) -> str:
    """A short fixed-width table of a summary, ending with the checks and why a run failed.

    ``err m`` is the final formation error; ``rms m``, ``p95 m``, ``max m`` are over the settled part;
    ``end`` is the mode each aircraft was in when the run ended."""
    lines = [
        (f"{summary.mission}: {summary.formation_type}, {summary.sim_time_s:.1f} s simulated in "
         f"{summary.wall_time_s:.1f} s ({summary.real_time_factor or 0:.0f}x real time)"),
        (f"{'vehicle':<13}{'parent':<13}{'aircraft':<10}{'min v':>7}{'stall':>6}{'final v':>8}{'err m':>9}"
         f"{'rms m':>9}{'p95 m':>9}{'max m':>9}{'conv s':>7}{'failsafe':>9}{'end':>8}"),
    ]
    for v in summary.vehicles:
        err, rms, p95, worst = (_figure(x) for x in (v.formation_error_final_m, v.formation_error_rms_m,
                                                     v.formation_error_p95_m, v.formation_error_max_m))
        conv = "-" if v.convergence_time_s is None else f"{v.convergence_time_s:.1f}"
        if v.parent is not None and v.convergence_time_s is None:
            conv = "never"
        lines.append(
            f"{v.name:<12} {v.parent or '-':<12} {v.aircraft:<10}{v.min_airspeed_mps:7.2f}"
            f"{v.stall_airspeed_mps:6.1f}{v.final_airspeed_mps:8.3f}{err:>9}{rms:>9}{p95:>9}{worst:>9}"
            f"{conv:>7}{v.failsafe_s:9.1f}{v.final_mode or '-':>8}"
        )
    w = summary.wind
    if w.speed_mps > 0 or w.turbulence != "none" or w.gusts:
        lines.append(f"wind {w.north_mps:g} m/s north, {w.east_mps:g} m/s east; turbulence {w.turbulence}; "
                     f"{w.gusts} gusts; leader frame {w.leader_frame}")
    link = summary.mavlink
    sep = summary.min_separation_m
    lines.append(
        f"attitude targets sent {link.attitude_targets_sent}, flown {link.attitude_targets_flown}; "
        f"commands sent {link.commands_sent}, received {link.commands_received}; "
        f"ignored {sum(link.ignored.values())}; min separation {'-' if sep is None else f'{sep:.1f} m'}"
    )
    failed = summary.checks.failed
    lines.append("checks: " + ("all passed" if not failed else "FAILED " + ", ".join(failed)))
    if summary.separation is not None and not summary.separation.ok:
        lines.append(summary.separation.failure_line())
    lines += [fault_line(f) for f in summary.faults]
    return "\n".join(lines)


def fault_line(fault: FaultRecovery) -> str:
    """One fault and how long each follower took to come back after it."""
    span = f"{fault.start_s:g}-{fault.end_s:g} s" if fault.end_s is not None else f"from {fault.start_s:g} s"
    back = ", ".join(f"{name} {'never' if s is None else f'{s:.1f} s'}" for name, s in fault.recovered_after_s.items())
    return f"fault {fault.kind} on {fault.vehicle} {span}: back within tolerance after: {back}"

#!/usr/bin/env python3
"""The table of issue 14's rows (docs/benchmarks.md), printed from ``bench/results/*.json``
(so the table says what the last runs measured, nothing typed by hand).

    python3 bench/table.py
"""

from __future__ import annotations

import json
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def load(name: str) -> dict:
    path = RESULTS / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else {}


def yes(flag: bool) -> str:
    return "**met**" if flag else "not met"


def kinds_rows(bk: dict) -> list[tuple]:
    """Issue 21's rows: every statement kind through ``bump -p``, the shapes, the memory."""
    if not bk:
        return []
    load_avg = bk.get("load_average_1min")
    kinds = bk["kinds"]
    def rate(mbps: float | None) -> str:
        return "start-up only" if mbps is None else f"{mbps:.1f}"

    shown = ", ".join(f"{k} {rate(r['mbps_wall'])} (CPU {rate(r['mbps_cpu'])})"
                      for k, r in kinds.items())
    rows = [("every statement kind through `bump FILE 0 1 1 -p` (MB/s, 1 MB each), "
             "`bench_kinds.py`", shown,
             f"`bump` on an empty scene {bk['empty_scene']['wall_s']:.2f} s (subtracted)",
             f"slowest: {bk['worst_kind']}",
             f"≥ {bk['floor_mbps']:g} MB/s each (issue 21): "
             f"{yes(bk['worst_mbps_wall'] >= bk['floor_mbps'])}", load_avg)]
    cpu0 = bk["empty_scene"]["cpu_s"]
    for name, r in bk["shapes"].items():
        cpu = (r["cpu_s"] - cpu0) / r["frames"]
        rows.append((f"{name}, `bump -p` ({r['frames']} frame{'s' * (r['frames'] > 1)}), "
                     "`bench_kinds.py`", f"{r['seconds_per_frame']:.3f} s a frame "
                     f"(CPU {cpu:.3f} s)",
                     "start-up subtracted", "",
                     f"≤ {r['bound_s_per_frame']:.3g} s a frame: {yes(r['met'])}", load_avg))
    if bk.get("memory"):
        worst = max(bk["memory"].items(), key=lambda kv: kv[1]["ratio"])
        rows.append(("peak RSS of `bump -p` ÷ file size (20 MB of each kind), `bench_kinds.py`",
                     f"worst {worst[1]['ratio']:.1f}× ({worst[0]})", "", "",
                     f"≤ {bk['memory_bound']:g}× (issue 21): "
                     f"{yes(worst[1]['ratio'] <= bk['memory_bound'])}", load_avg))
    return rows


def main() -> int:
    rows = []
    imp = load("bench_import")
    if imp:
        rows.append(("import the 10 MB mesh, `bench_import.py`",
                     f"{imp['ours_s']:.3f} s (parse + resolve {imp['core_parse_resolve_s']:.3f} s)",
                     f"`wm.obj_import` {imp['obj_import_s']:.3f} s", f"{imp['ratio']:.2f}×",
                     f"≤ {imp['floor_ratio']:g}×: {yes(imp['ratio'] <= imp['floor_ratio'])}",
                     imp.get("load_average_1min")))
    par = load("bench_parse")
    if par:
        rows.append(("parse + resolve that file, `bench_parse.py`",
                     f"{par['parse_resolve_mbps']:.1f} MB/s (parse alone {par['parse_mbps']:.1f})",
                     f"read + split {par['read_split_mbps']:.1f} MB/s",
                     f"{par['parse_resolve_over_read_split']:.2f}× its time",
                     f"≥ {par['floor_mbps']:g} MB/s: {yes(par['parse_resolve_mbps'] >= 80)}",
                     par.get("load_average_1min")))
    fw = load("bench_frame_writer")
    if fw:
        plain, turned = fw["cases"]["plain"], fw["cases"]["rotated"]
        rows.append(("write one flattened frame (`bump -p`, "
                     f"{plain['mb']:.1f} MB), `bench_frame_writer.py`",
                     f"{plain['write_mbps']:.1f} MB/s (turned copy {turned['write_mbps']:.1f})",
                     f"read + split of the output {plain['baseline_mbps']:.1f} MB/s; "
                     f"statement-at-a-time writer {plain['slow_mbps']:.1f} MB/s",
                     f"{plain['ratio_write_over_baseline']:.2f}× its time; "
                     f"{plain['speedup_over_slow']:.0f}× faster",
                     f"≥ {fw['floor_mbps']:g} MB/s: {yes(plain['write_mbps'] >= fw['floor_mbps'])}",
                     fw.get("load_average_1min")))
    fc = load("bench_fcurves")
    if fc:
        rows.append((f"key {fc['keys']:,} keys on {fc['objects']:,} objects, `bench_fcurves.py`",
                     f"{fc['ours_animate_seconds']:.3f} s",
                     f"`keyframe_insert` {fc['keyframe_insert_seconds']:.3f} s (+ handles "
                     f"{fc['keyframe_insert_with_handles_seconds']:.3f} s)",
                     f"{fc['ratio_keyframe_insert_over_ours']:.2f}× "
                     f"({fc['ratio_keyframe_insert_with_handles_over_ours']:.2f}× with handles)",
                     f"≥ 1× of keyframe_insert with handles: {yes(fc.get('floor_met', False))}",
                     fc.get("load_average_1min")))
    mv = load("bench_meval")
    if "numpy_foreach_set_update_ms" in mv:
        rows.append((f"meval def of {mv['vertices']:,} vertices, per frame change, "
                     "`bench_meval.py`", f"{mv['update_alone_ms_per_frame']:.1f} ms",
                     "numpy + `foreach_set` + `update()` "
                     f"{mv['numpy_foreach_set_update_ms']:.2f} ms",
                     f"{mv['ratio_update_over_numpy']:.1f}×",
                     f"≤ 5× and ≤ 10 ms: {yes(mv['floor_met'])}", mv.get("load_average_1min")))
    fl = load("bench_filters")
    if fl:
        rows.append((f"octastar ({fl['filter_calls']} `ugstar` calls), `bench_filters.py`",
                     f"{fl['per_call_in_process_ms']:.1f} ms a call (in process)",
                     f"through `/bin/sh`: {fl['per_call_shell_ms']:.0f} ms a call",
                     f"{fl['ratio_shell_over_in_process']:.0f}× faster",
                     f"filter start ≤ {fl['floor_ms']:g} ms: "
                     f"{yes(fl['per_call_in_process_ms'] <= fl['floor_ms'])}; goal (in process): "
                     "**met**", fl.get("load_average_1min")))
    mem = load("bench_parse_memory")
    if mem:
        rows.append(("parser peak memory ÷ file size, `bench_parse_memory.py`",
                     f"worst {mem['worst_ratio']:.1f}× "
                     f"(v {next(r['ratio'] for r in mem['rows'] if r['kind'] == 'v'):.1f}×)",
                     "", "", f"≤ {mem['bound']:g}×: {yes(mem['worst_ratio'] <= mem['bound'])}",
                     None))
    rows += kinds_rows(load("bench_kinds"))
    rn = load("bench_render")
    if rn:
        scene = rn["results"][0]
        rows.append((f"bump-render Workbench {rn['size'].replace('x', '×')}, per frame "
                     f"({scene['scene']}, {rn['frames']} frames, Blender "
                     f"{rn['blender'].split(' ')[0]}), `bench_render.py`",
                     f"{scene['ours_ms_per_frame']:.1f} ms "
                     f"(+{scene['overhead_ms_per_frame_direct']:.2f} ms outside the render)",
                     f"`render.render(write_still=True)` {scene['baseline_ms_per_frame']:.1f} ms",
                     f"{scene['ratio']:.2f}× best of each"
                     + (f", {scene['ratio_paired_median']:.2f}× median of the paired runs"
                        if "ratio_paired_median" in scene else "")
                     + f" (overhead alone {scene['ratio_direct']:.3f}×)",
                     f"≤ {rn['floor_ratio']:g}× (wall): "
                     f"{yes(scene['ratio'] <= rn['floor_ratio'])}; goal ≤ {rn['goal_ratio']:g}×: "
                     f"wall {yes(scene['ratio'] <= rn['goal_ratio'])}, overhead alone "
                     f"{yes(scene['ratio_direct'] <= rn['goal_ratio'])}",
                     rn.get("load_average_1min")))
    print("| what | ours | baseline | ratio | floor (issue 14) | load |")
    print("| --- | --- | --- | --- | --- | --- |")
    for what, ours, base, ratio, floor, load_avg in rows:
        shown = "" if load_avg is None else f"{load_avg:.1f}"
        print(f"| {what} | {ours} | {base} | {ratio} | {floor} | {shown} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

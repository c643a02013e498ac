"""``roachevo render`` and ``roachevo export``: a stored design as images, MJCF, YAML and STL."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from roachevo.cli.console import err

RunDirArgument = Annotated[Path, typer.Argument(metavar="RUN_DIR", help="A run directory.")]
DesignOption = Annotated[
    str,
    typer.Option(
        "--design",
        "--pick",
        metavar="best|initial|standard|front:K|cell:KEY",
        help="Which stored evaluation: the best search row, the initial or the standard "
        "design, a pareto run's K-th front member (the K column of `roachevo show`), or the "
        "elite of an atlas cell (cell:sphere,1).",
    ),
]


RenderOut = Annotated[
    Path | None,
    typer.Option(
        "--out",
        help="FILE.png (a still), .gif or .mp4 (needs imageio-ffmpeg); "
        "default: NAME-DESIGN.png in the current directory.",
    ),
]
CloseupOption = Annotated[
    bool, typer.Option("--closeup", help="A close-up of the front leg tips, standing (PNG).")
]
FpsOption = Annotated[
    float, typer.Option("--fps", help="Video frames per second of simulated time.")
]
AtOption = Annotated[
    float | None,
    typer.Option("--at", help="Time of a still (s of simulated time); default: the end."),
]


def render(
    run_dir: RunDirArgument,
    design: DesignOption = "best",
    out: RenderOut = None,
    closeup: CloseupOption = False,
    width: Annotated[int, typer.Option("--width", help="Image width (pixels).")] = 640,
    height: Annotated[int, typer.Option("--height", help="Image height (pixels).")] = 480,
    fps: FpsOption = 30.0,
    at: AtOption = None,
) -> None:
    """Replay a stored evaluation exactly and render it headless (PNG, GIF or MP4)."""
    from roachevo.report.render import RenderRequest, default_out, render_run

    target = (
        out
        if out is not None
        else default_out(run_dir, design.replace(":", "").replace(",", "-"), closeup)
    )
    request = RenderRequest(run_dir, target, design, closeup, width, height, fps, at)
    result = render_run(request)
    for warning in result.warnings:
        err.print(f"warning: {warning}", markup=False)
    err.print(
        f"wrote {result.path} ({result.frames} frame(s), {result.chosen.which} design of "
        f"{result.chosen.run_name}, replayed objective {result.objective:.6g}, "
        f"GL {result.backend})",
        markup=False,
    )


def export(
    run_dir: RunDirArgument,
    out: Annotated[
        Path, typer.Option("--out", help="Directory to write into (created if missing).")
    ],
    design: DesignOption = "best",
    units: Annotated[str, typer.Option("--units", metavar="m|mm", help="Units of tip.stl.")] = "m",
) -> None:
    """Write robot.xml (standalone MJCF), design.yaml and tip.stl for a stored design."""
    from roachevo.report.export import export_run

    result = export_run(run_dir, out, design, units)
    names = ", ".join(p.name for p in result.files)
    err.print(
        f"wrote {names} in {out} ({result.chosen.which} design of {result.chosen.run_name}, "
        f"generation {result.chosen.row.generation}; tip.stl: {result.triangles} triangles "
        f"in {units})",
        markup=False,
    )

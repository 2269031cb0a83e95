"""``elcaps warmup``: compile every kernel once into numba's on-disk cache.

elcaps's kernels are compiled by numba on first use and cached on disk (``cache=True``). From an
empty cache the first fit and the first checks of a process compile them, which takes minutes;
from a filled cache they load in about a second. ``elcaps warmup`` runs each kind of call once on
a small robot (panda by default) so that the cache is filled once per environment, container
image or Dask / Ray worker image (docs/cold_start.md). The kernels are typed by argument types,
not by the robot, so one robot fills the cache for every robot.

Each step prints one line with its time and how many kernels it compiled and how many it loaded
from the cache; the last line says where the cache is (``NUMBA_CACHE_DIR`` if set, else the
``__pycache__`` folders beside the package's modules).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

from .common import add_json_argument, print_json

SHAPE_KINDS = ("sphere", "capsule", "ellipsoid", "elliptical_capsule")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("warmup", help="compile every kernel once into numba's cache (once per environment / image)")
    p.add_argument("--robot", default="panda", help="robot the calls run on (default: panda; any robot fills "
                                                    "the cache for all)")
    add_json_argument(p)
    p.set_defaults(func=run)


def _dispatchers() -> Iterator[Any]:
    """Every numba dispatcher defined in an imported ``elcaps`` module."""
    from numba.core.dispatcher import Dispatcher

    seen: set[int] = set()
    for name, mod in list(sys.modules.items()):
        if not (name == "elcaps" or name.startswith("elcaps.")) or mod is None:
            continue
        for obj in list(vars(mod).values()):
            if isinstance(obj, Dispatcher) and id(obj) not in seen and obj.py_func.__module__ == name:
                seen.add(id(obj))
                yield obj


def kernel_counts() -> tuple[int, int]:
    """(compiled in this process, loaded from the cache) over every elcaps kernel signature."""
    compiled = loaded = 0
    for d in _dispatchers():
        compiled += sum(d._cache_misses.values())
        loaded += sum(d._cache_hits.values())
    return compiled, loaded


def cache_location() -> str:
    """Where numba keeps elcaps's compiled kernels."""
    from ..fitting import _kernels

    path = _kernels.nelder_mead._cache.cache_path  # type: ignore[attr-defined]
    cache_dir = os.environ.get("NUMBA_CACHE_DIR")  # what numba reads at import
    if cache_dir:
        return f"NUMBA_CACHE_DIR={cache_dir} (this package's kernels under {path})"
    return f"beside the package ({path} and the other __pycache__ folders of {os.path.dirname(_kernels.__file__)}/..)"


def _steps(robot_name: str) -> dict[str, tuple[str, Callable[[dict[str, Any]], None]]]:
    """The calls that compile the kernels, by key: (label, call); each call gets and fills a shared
    state dict (``"load"`` first; ``"fit"`` or ``"shipped"`` before the checks that need a body)."""

    def load(s: dict[str, Any]) -> None:
        from ..robot.model import load_robot

        s["robot"] = load_robot(robot_name)
        s["Q"] = s["robot"].random_configurations(300, seed=0)

    def fit_auto(s: dict[str, Any]) -> None:
        from ..fitting import fit

        s["body"] = fit(s["robot"])

    def shipped_body(s: dict[str, Any]) -> None:  # a body without compiling the fitter (PARTS[1])
        from ..body import BodyModel
        from ..robot.files import shipped_model_path

        s["body"] = BodyModel.load(shipped_model_path(robot_name))

    def checks(s: dict[str, Any], body: Any, exact: str | None = None) -> None:
        from ..check.checker import Checker

        checker = Checker(s["robot"], body, exact=exact)
        q = s["Q"]
        for batch in (q[0], q[:4], q[:256]):  # one configuration, the serial and the parallel kernels
            checker.distances(batch)
            checker.distances(batch, cutoff=0.01)
            checker.in_collision(batch)
            checker.min_distance(batch)
            checker.colliding_pairs(batch)
        checker.distance_jacobian(q[0])
        if exact is None:
            query = checker.query()
            query.distances(q[0])
            query.in_collision(q[0])
            query.min_distance(q[0])
            checker.motion_free(q[0], q[1], max_step=0.05)

    def checker_auto(s: dict[str, Any]) -> None:
        checks(s, s["body"])

    def checker_kinds(s: dict[str, Any]) -> None:
        from ..fitting import fit

        for kind in SHAPE_KINDS:
            checks(s, fit(s["robot"], shapes=kind, pairs=s["body"].pairs))

    def checker_paper(s: dict[str, Any]) -> None:
        from ..check.checker import Checker

        checker = Checker(s["robot"], s["body"], method="paper")
        for batch in (s["Q"][0], s["Q"][:4], s["Q"][:256]):
            checker.in_collision(batch)

    def frames(s: dict[str, Any]) -> None:  # the workspace's wrist cells (paper.workspace_grid)
        from ..robot.kinematics import compile_kinematics

        model = s["robot"].model
        fid = max(range(model.nframes), key=lambda i: model.frames[i].parentJoint)  # a frame the joints move
        compile_kinematics(model, [model.frames[fid].parentJoint]).frame_placements(model, s["Q"][:4], [fid])

    def exact_tier(mode: str) -> Callable[[dict[str, Any]], None]:
        return lambda s: checks(s, s["body"], exact=mode)

    return {"load": (f"load {robot_name}", load), "fit": ("fit (auto: every shape kind)", fit_auto),
            "shipped": (f"shipped model of {robot_name}", shipped_body),
            "checker": ("Checker: distances, in_collision, min_distance, colliding_pairs, query, jacobian, motion",
                        checker_auto),
            "kinds": ("Checker on each shape kind (" + ", ".join(SHAPE_KINDS) + ")", checker_kinds),
            "paper": ("Checker(method='paper')", checker_paper),
            "frames": ("frame placements (workspace)", frames),
            "hulls": ("exact tier on hulls", exact_tier("hulls")),
            "meshes": ("exact tier on meshes", exact_tier("meshes"))}


EVERY_STEP = ("load", "fit", "checker", "kinds", "paper", "frames", "hulls", "meshes")
# Two halves of the steps that compile about equally long, for two processes with caches of their
# own (elcaps.cli.kernel_cache): the fitter, the checker and the meshes tier (about 230 + 40 s on the
# 2-core sandbox); the hulls tier on the shipped model (about 250 s, the checker's kernels it reaches
# included) and the workspace's frame placements (a few seconds). Together they cover EVERY_STEP.
PARTS = (("load", "fit", "checker", "kinds", "paper", "meshes"), ("load", "shipped", "hulls", "frames"))


def warmup(robot: str = "panda", say: Callable[[str], None] | None = None, part: int | None = None) -> dict[str, Any]:
    """Run every kind of call once so that numba's cache holds every kernel.

    ``say`` gets one progress line per step; ``part``: run only the steps of ``PARTS[part]``. Returns
    ``{"steps": [{"step", "seconds", "compiled", "loaded"}], "seconds", "compiled", "loaded", "cache"}``
    (kernel signatures compiled in this process / loaded from the cache).
    """
    import warnings

    say = say or (lambda text: None)
    state: dict[str, Any] = {}
    rows = []
    t_all = time.perf_counter()
    every = _steps(robot)
    steps = [every[k] for k in (PARTS[part] if part is not None else EVERY_STEP)]
    for i, (name, fn) in enumerate(steps, 1):
        c0, l0 = kernel_counts()
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an unsafe SRDF's warning is not news here
            fn(state)
        seconds = time.perf_counter() - t
        c1, l1 = kernel_counts()
        rows.append({"step": name, "seconds": seconds, "compiled": c1 - c0, "loaded": l1 - l0})
        say(f"[{i}/{len(steps)}] {name}: {seconds:.1f} s, {c1 - c0} kernels compiled, {l1 - l0} loaded from the cache")
    compiled, loaded = kernel_counts()
    out = {"robot": robot, "steps": rows, "seconds": time.perf_counter() - t_all, "compiled": compiled,
           "loaded": loaded, "cache": cache_location()}
    say(f"done in {out['seconds']:.1f} s: {compiled} kernels compiled, {loaded} loaded; cache: {out['cache']}")
    return out


def run(args: argparse.Namespace) -> int:
    out = warmup(args.robot, say=None if args.json else (lambda text: print(text, flush=True)))
    if args.json:
        print_json(out)
    return 0

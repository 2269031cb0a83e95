"""Fuzzing: mutated real URDF and model files make the loaders raise an ElcapsError or succeed.

Never another exception, a hang or a crash. Mutations are seeded: truncations, byte flips,
deleted or duplicated elements / attributes, numbers replaced by strings, NaN or huge values.
URDF copies are written next to symlinks of the original's mesh folders, so mesh paths resolve.
"""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from elcaps.body import BodyModel
from elcaps.errors import ElcapsError
from elcaps.robot.files import example_robot_data_robots, shipped_model_path
from elcaps.robot.model import load_robot

URDFS = {
    "panda": "panda_description/urdf/panda.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
}
MODELS = ("panda", "ur5", "g1")
_NUMBER = re.compile(r"-?\d+\.?\d*(?:[eE][-+]?\d+)?")
_REPLACEMENTS = ("nan", "inf", "-inf", "1e308", "-1e308", "abc", "", "0x10", "1e-320", "  ")


def _mutate_text(text: str, rng: np.random.Generator) -> str:
    how = rng.integers(6)
    if how == 0:  # truncation
        return text[: int(rng.integers(len(text)))]
    if how == 1:  # byte flips
        data = bytearray(text.encode())
        for _ in range(int(rng.integers(1, 8))):
            data[int(rng.integers(len(data)))] ^= 1 << int(rng.integers(8))
        return data.decode("utf-8", errors="replace")
    if how == 2:  # numbers replaced by strings, NaN, huge values
        numbers = list(_NUMBER.finditer(text))
        for m in sorted(rng.choice(numbers, size=min(len(numbers), int(rng.integers(1, 6))), replace=False),
                        key=lambda m: -m.start()):
            text = text[: m.start()] + str(rng.choice(_REPLACEMENTS)) + text[m.end():]
        return text
    return ""  # element / attribute mutation, done on the tree


def _mutate_tree(text: str, rng: np.random.Generator) -> str:
    root = ET.fromstring(text)
    parents = [(p, c) for p in root.iter() for c in list(p)]
    for _ in range(int(rng.integers(1, 4))):
        p, c = parents[int(rng.integers(len(parents)))]
        how = rng.integers(4)
        if how == 0 and c in list(p):
            p.remove(c)  # deleted element
        elif how == 1:
            p.append(ET.fromstring(ET.tostring(c)))  # duplicated element
        elif how == 2 and c.attrib:
            del c.attrib[str(rng.choice(sorted(c.attrib)))]  # deleted attribute
        elif c.attrib:
            key = str(rng.choice(sorted(c.attrib)))
            c.attrib[key] = str(rng.choice(_REPLACEMENTS))  # attribute value replaced
    return ET.tostring(root, encoding="unicode")


def _mutated_urdf(original: Path, folder: Path, rng: np.random.Generator, k: int) -> Path:
    text = original.read_text()
    out = _mutate_text(text, rng) or _mutate_tree(text, rng)
    path = folder / f"mutant_{k}.urdf"
    path.write_text(out, errors="replace")
    return path


def _mirror(original: Path, tmp_path: Path) -> Path:
    """A folder next to which the URDF's relative and package:// mesh paths still resolve."""
    folder = tmp_path / original.parent.name
    folder.mkdir()
    for sibling in original.parent.parent.iterdir():
        if sibling.name != original.parent.name:
            (tmp_path / sibling.name).symlink_to(sibling)
    return folder


def _fuzz_urdfs(tmp_path: Path, count: int, seed: int) -> dict[str, int]:
    outcomes = {"loaded": 0, "rejected": 0}
    rng = np.random.default_rng(seed)
    for name, rel in URDFS.items():
        original = example_robot_data_robots() / rel
        base = tmp_path / name
        base.mkdir()
        folder = _mirror(original, base)
        for k in range(count):
            path = _mutated_urdf(original, folder, rng, k)
            try:
                robot = load_robot(path)
            except ElcapsError:
                outcomes["rejected"] += 1
                continue
            # what loaded is usable: finite placements and vertices
            q = robot.random_configurations(2, seed=k)
            robot.check_configurations(q)
            for link in robot.links:
                assert np.all(np.isfinite(robot.vertices(link))), (path, link)
            assert all(np.all(np.isfinite(p.homogeneous)) for p in robot.link_placements(q[0]).values()), path
            outcomes["loaded"] += 1
    return outcomes


def _mutate_json(doc, rng: np.random.Generator):
    """Mutate one random leaf or container of a JSON document in place; return the document."""
    nodes = []

    def walk(node, parent, key):
        nodes.append((node, parent, key))
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, node, k)
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, node, i)

    walk(doc, None, None)
    for _ in range(int(rng.integers(1, 4))):
        node, parent, key = nodes[int(rng.integers(len(nodes)))]
        if parent is None or (isinstance(parent, list) and key >= len(parent)):
            continue  # the root, or an element an earlier mutation deleted
        how = rng.integers(5)
        values = ["0.05", True, None, math.nan, math.inf, 1e300, -1.0, 0, [], {}, "panda_link1", [1, 2]]
        if how == 0:
            parent[key] = values[int(rng.integers(len(values)))]
        elif how == 1 and isinstance(parent, dict):
            parent.pop(key, None)
        elif how == 2 and isinstance(parent, list):
            parent.append(json.loads(json.dumps(node)))  # duplicated element
        elif how == 3 and isinstance(node, (int, float)) and not isinstance(node, bool):
            parent[key] = node * float(rng.choice([-1.0, 1.001, 1e6, 0.0]))
        elif isinstance(parent, list) and key < len(parent):
            del parent[key]
    return doc


def _fuzz_models(tmp_path: Path, count: int, seed: int) -> dict[str, int]:
    outcomes = {"loaded": 0, "rejected": 0}
    rng = np.random.default_rng(seed)
    for name in MODELS:
        text = shipped_model_path(name).read_text()
        for k in range(count):
            if rng.random() < 0.3:
                out = _mutate_text(text, rng) or text[: int(rng.integers(len(text)))]
            else:
                out = json.dumps(_mutate_json(json.loads(text), rng))
            path = tmp_path / f"{name}_{k}.json"
            path.write_text(out, errors="replace")
            try:
                body = BodyModel.load(path)
            except ElcapsError:
                outcomes["rejected"] += 1
                continue
            for item in body.shapes:  # what loaded is a valid, finite model
                assert np.all(np.isfinite(item.shape.packed()[1])), path
            outcomes["loaded"] += 1
    return outcomes


def test_mutated_urdfs_load_or_raise_elcaps_errors(tmp_path):
    outcomes = _fuzz_urdfs(tmp_path, count=30, seed=1)
    assert outcomes["rejected"] > 0


def test_mutated_model_files_load_or_raise_elcaps_errors(tmp_path):
    outcomes = _fuzz_models(tmp_path, count=150, seed=2)
    assert outcomes["rejected"] > 0 and outcomes["loaded"] > 0


def test_mutated_mesh_file_is_an_elcaps_error(tmp_path):
    """A collision mesh truncated or overwritten with garbage: a clear error, not a crash."""
    original = example_robot_data_robots() / URDFS["ur5"]
    text = original.read_text()
    mesh_dir = tmp_path / "meshes"
    mesh_dir.mkdir()
    rng = np.random.default_rng(3)
    mesh = re.search(r'<collision>.*?filename="([^"]+)"', text, flags=re.S).group(1)
    for k, content in enumerate([b"", b"solid x\nendsolid", bytes(rng.integers(0, 256, 300, dtype=np.uint8))]):
        bad = mesh_dir / f"bad_{k}.stl"
        bad.write_bytes(content)
        path = tmp_path / f"ur5_{k}.urdf"
        path.write_text(text.replace(mesh, str(bad)))
        try:
            robot = load_robot(path)
        except ElcapsError:
            continue
        assert all(np.all(np.isfinite(robot.vertices(link))) for link in robot.links)


@pytest.mark.slow
def test_many_mutated_files(tmp_path):
    (tmp_path / "urdf").mkdir()
    (tmp_path / "model").mkdir()
    urdf = _fuzz_urdfs(tmp_path / "urdf", count=80, seed=11)
    model = _fuzz_models(tmp_path / "model", count=1500, seed=12)
    assert urdf["rejected"] > 0 and model["rejected"] > 0

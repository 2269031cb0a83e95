"""The ``elcaps.model/1`` file: round trip, atomic write, and one clear error per kind of bad file."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from elcaps.body import FORMAT, BodyModel, LinkShape
from elcaps.errors import ModelFormatError, RobotFileNotFoundError, UnknownLinkError
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere

ROT = np.array([[0.36, 0.48, -0.8], [-0.8, 0.6, 0.0], [0.48, 0.64, 0.6]])


def example_body() -> BodyModel:
    shapes = [
        LinkShape("torso", EllipticalCapsule([0, 0, 0.1], ROT, 0.16, 0.11, 0.06, 0.2)),
        LinkShape("arm", Capsule([0, 0, 0], [0, 0, -0.2], 0.05)),
        LinkShape("arm", Sphere([0, 0, -0.25], 0.04)),
        LinkShape("girdle", Ellipsoid([0, 0, 0], np.eye(3), [0.23, 0.08, 0.06])),
    ]
    return BodyModel("toy", "toy.urdf", shapes, [("arm", "torso")], {"method": "test"}, {"note": "kept"})


def test_round_trip_keeps_shapes_pairs_and_extra_keys(tmp_path):
    body = example_body()
    path = body.save(tmp_path / "toy.json")
    doc = json.loads(path.read_text())
    assert doc["format"] == FORMAT and doc["note"] == "kept"
    back = BodyModel.load(path, robot_links=["torso", "arm", "girdle"])
    assert back.links == ["torso", "arm", "girdle"] and len(back.shapes_of("arm")) == 2
    assert back.pairs == [("arm", "torso")] and back.extra == {"note": "kept"} and back.fit == {"method": "test"}
    pts = np.random.default_rng(0).normal(scale=0.2, size=(3000, 3))
    for a, b in zip(body.shapes, back.shapes, strict=True):
        assert a.link == b.link and a.shape.kind == b.shape.kind
        np.testing.assert_array_equal(a.shape.contains(pts), b.shape.contains(pts))
        assert a.shape.volume == pytest.approx(b.shape.volume, rel=1e-12)


def test_save_is_atomic_and_leaves_nothing_behind(tmp_path, monkeypatch):
    body = example_body()
    target = tmp_path / "model.json"
    body.save(target)
    before = target.read_text()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        body.with_pairs([]).save(target)
    assert target.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.json"]


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(format="elcaps.model/0"), "format"),
        (lambda d: d.pop("shapes"), "missing key 'shapes'"),
        (lambda d: d.pop("pairs"), "missing key 'pairs'"),
        (lambda d: d["shapes"][0].pop("link"), "no 'link'"),
        (lambda d: d["shapes"][1].pop("radius"), "radius"),
        (lambda d: d["shapes"][0].update(shape="cone"), "cone"),
        (lambda d: d["pairs"].append(["arm"]), "pairs"),
    ],
)
def test_bad_documents_raise_one_clear_error(tmp_path, edit, message):
    doc = example_body().to_dict()
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFormatError, match=message):
        BodyModel.load(path)


def test_not_json_and_missing_file(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("{not json")
    with pytest.raises(ModelFormatError, match="not JSON"):
        BodyModel.load(path)
    with pytest.raises(RobotFileNotFoundError):
        BodyModel.load(tmp_path / "missing.json")


def test_links_the_robot_does_not_have(tmp_path):
    path = example_body().save(tmp_path / "toy.json")
    with pytest.raises(UnknownLinkError, match="girdle"):
        BodyModel.load(path, robot_links=["torso", "arm"])

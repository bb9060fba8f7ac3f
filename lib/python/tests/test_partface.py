"""partface from Python: each call on the default data and on synthetic meshes, against the command."""
import pathlib
import re

import numpy as np
import pytest

import partface
from conftest import SOURCE


def quad_grid(n=4):
    """A flat n x n grid of unit quads: ((n+1)^2, 3) float64 vertices, (n^2, 4) int polygons."""
    xs, ys = np.meshgrid(np.arange(n + 1, dtype=float), np.arange(n + 1, dtype=float))
    V = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    F = [[j * (n + 1) + i, j * (n + 1) + i + 1, (j + 1) * (n + 1) + i + 1, (j + 1) * (n + 1) + i]
         for j in range(n) for i in range(n)]
    return V, np.array(F, dtype=np.int32)


@pytest.mark.parametrize("ext", ["obj", "ply"])
def test_a_written_mesh_reads_back(tmp_path, ext):
    V, F = quad_grid()
    V[:, 2] = 0.1 * V[:, 0] * V[:, 1]
    partface.write_mesh(tmp_path / f"g.{ext}", V, F)
    V2, F2 = partface.read_mesh(tmp_path / f"g.{ext}")
    assert V2.dtype == np.float64 and V2.shape == V.shape
    np.testing.assert_allclose(V2, V, rtol=0, atol=1e-6)
    assert isinstance(F2, np.ndarray) and F2.shape == (16, 4)
    np.testing.assert_array_equal(F2, F)


def test_mixed_polygons_come_back_as_a_list(tmp_path):
    V, F = quad_grid(1)
    V = np.vstack([V, [[2.0, 0.5, 0.0]]])
    partface.write_mesh(tmp_path / "m.obj", V, [list(F[0]), [1, 4, 3]])
    _, F2 = partface.read_mesh(tmp_path / "m.obj")
    assert isinstance(F2, list) and [len(f) for f in F2] == [4, 3]


def test_arrays_of_the_wrong_shape_or_dtype_raise_value_error(tmp_path):
    V, F = quad_grid()
    with pytest.raises(ValueError, match="float64"):
        partface.write_mesh(tmp_path / "a.obj", V.astype(np.float32), F)
    with pytest.raises(ValueError, match=r"\(#V, 3\)"):
        partface.write_mesh(tmp_path / "a.obj", V[:, :2].copy(), F)
    with pytest.raises(ValueError, match="integer"):
        partface.write_mesh(tmp_path / "a.obj", V, F.astype(float))
    with pytest.raises(ValueError, match="rows"):
        partface.write_field(tmp_path / "a.vtp", V, F, bad=np.zeros(3))
    assert not (tmp_path / "a.obj").exists() and not (tmp_path / "a.vtp").exists()


def test_library_errors_raise_partface_error_with_its_message(tmp_path):
    with pytest.raises(partface.Error, match="missing.obj"):
        partface.read_mesh(tmp_path / "missing.obj")
    (tmp_path / "not_a_model.h5").write_text("text")
    with pytest.raises(partface.Error, match="not_a_model.h5"):
        partface.Model.load(str(tmp_path / "not_a_model.h5"))
    with pytest.raises(partface.Error, match="unknown measurement"):
        partface.home_parts("XX")
    V, F = quad_grid()
    with pytest.raises(partface.Error, match=r"g\.stl: unsupported output format"):
        partface.write_mesh(tmp_path / "g.stl", V, F)


def read_vtp_arrays(path):
    """Every DataArray of a .vtp written in the appended raw format (UInt64 headers), by name."""
    data = path.read_bytes()
    head, _, rest = data.partition(b'<AppendedData encoding="raw">\n_')
    types = {"Float64": np.float64, "Int32": np.int32, "Int64": np.int64}
    out = {}
    for m in re.finditer(rb'<DataArray type="(\w+)"(?: Name="(\w+)")?(?: NumberOfComponents="(\d)")? '
                         rb'format="appended" offset="(\d+)"', head):
        kind, name, comps, offset = m.group(1).decode(), m.group(2), m.group(3), int(m.group(4))
        size = int(np.frombuffer(rest, np.uint64, 1, offset)[0])
        values = np.frombuffer(rest, types[kind], size // np.dtype(types[kind]).itemsize, offset + 8)
        out[name.decode() if name else "points"] = values.reshape(-1, int(comps)) if comps else values
    return out


def test_a_field_file_holds_its_arrays(tmp_path):
    V, F = quad_grid()
    part = np.arange(len(V), dtype=np.int32) % 3
    partface.write_field(tmp_path / "f.vtp", V, F, height=V[:, 0] * 2.0, offset=V * 0.5, part=part)
    a = read_vtp_arrays(tmp_path / "f.vtp")
    np.testing.assert_array_equal(a["points"], V)
    np.testing.assert_array_equal(a["height"].ravel(), V[:, 0] * 2.0)
    np.testing.assert_array_equal(a["offset"], V * 0.5)
    np.testing.assert_array_equal(a["part"], part)
    np.testing.assert_array_equal(a["connectivity"], F.ravel())
    np.testing.assert_array_equal(a["offsets"], np.arange(1, len(F) + 1) * F.shape[1])


def test_names_and_home_parts():
    assert partface.part_names() == ["eyes", "nose", "mouth", "ears", "mask"]
    names = partface.measurement_names()
    assert len(names) == 33 and "NB" in names
    assert partface.home_parts("NB") == ["nose"]
    assert partface.__version__.count(".") == 2


def test_a_model_loads_with_its_parts_and_measurements(model_path):
    m = partface.Model.load(str(model_path))
    V, F = m.reference
    assert V.shape == (11248, 3) and F.shape[1] == 4
    assert m.labels.shape == (11248,) and set(np.unique(m.labels)) <= set(range(5))
    assert set(m.selected) == set(partface.part_names())
    assert all(0 < m.selected[p] <= m.eigenvectors[p] for p in m.selected)
    assert len(m.landmarks) > 40 and all(0 <= v < 11248 for vs in m.landmarks.values() for v in vs)
    pos = m.landmark_positions(V)
    assert set(pos) == set(m.landmarks)
    one = next(n for n, vs in m.landmarks.items() if len(vs) == 1)
    np.testing.assert_array_equal(pos[one], V[m.landmarks[one][0]])
    assert "NB" in sum(m.measurements.values(), [])
    assert m.home_part("NB") == ["nose"]


def test_measurements_equal_the_commands(model_path, cli, tmp_path):
    m = partface.Model.load(str(model_path))
    V, F = m.reference
    partface.write_mesh(tmp_path / "mean.obj", V, F)
    rows = [line.split(",") for line in cli("measure", "--unit", "mm", tmp_path / "mean.obj", "--csv").splitlines()[1:]]
    # The command measures the mesh as written (OBJ text: coordinates to 6 digits): Python measures that too.
    W, _ = partface.read_mesh(tmp_path / "mean.obj")
    got = m.measure(W)
    assert len(got) == 33 and len(rows) == 33
    for row in rows:
        assert f"{got[row[0]]:.4f}" == row[2], row[0]
    assert max(abs(m.measure(V)[k] - got[k]) for k in got) < 1e-3
    with pytest.raises(ValueError, match="vertices"):
        m.measure(V[:100].copy())


def test_an_edit_writes_the_commands_mesh_byte_for_byte(model_path, cli, tmp_path):
    m = partface.Model.load(str(model_path))
    V, F = m.reference
    cli("edit", model_path, "--set", "NB=+3mm", "--out", tmp_path / "cli.obj")
    r = m.edit(V, {"NB": 3.0})
    partface.write_mesh(tmp_path / "py.obj", r.written, F)
    assert (tmp_path / "py.obj").read_bytes() == (tmp_path / "cli.obj").read_bytes()
    assert r.reached and r.moved_parts == ["nose"] and r.home_parts == ["nose"]
    assert abs(r.achieved["NB"] - 3.0) < 0.03 and abs(r.requested["NB"] - 3.0) < 1e-9
    assert r.displacement.shape == (11248,) and r.displacement.max() == pytest.approx(r.max_mm)
    # Local: nothing moves outside the nose and its rings.
    assert r.locality == 0.0 and r.displacement[~r.zone].max() == 0.0
    assert np.isfinite(r.crease) and r.crease >= 0.0


def test_edit_many_equals_one_edit_at_a_time(model_path):
    m = partface.Model.load(str(model_path))
    V, _ = m.reference
    requests = [{"NB": 2.0}, {"LL": "+4mm"}, {"NB": -1.5}]
    many = m.edit_many(V, requests)
    assert len(many) == 3
    for req, r in zip(requests, many):
        np.testing.assert_array_equal(r.written, m.edit(V, req).written)
    assert many[1].moved_parts == ["mouth"]
    with pytest.raises(partface.Error, match="unknown measurement"):
        m.edit(V, {"XX": 1.0})


def test_a_reconstruction_is_close_to_a_train_like_face(model_path):
    m = partface.Model.load(str(model_path))
    V, _ = m.reference
    r = m.reconstruct(V)
    assert r["V"].shape == V.shape and r["error_mm"].shape == (11248,)
    assert 0.0 <= r["dge"] < 1.0  # the mean face is in the model's span
    shifted = m.reconstruct(V + np.array([10.0, 0.0, 0.0]))  # another frame: reconstructed in it
    np.testing.assert_allclose(shifted["V"], r["V"] + np.array([10.0, 0.0, 0.0]), atol=1e-6)


def test_every_method_edits_and_the_example_matches_the_command(model_path, cli, tmp_path):
    import runpy
    manifest = model_path.parent / "faces" / "manifest.csv"
    names = ["ours-local", "global", "cpca"]
    ms = partface.Methods(str(model_path), str(manifest), names)
    assert ms.names == names and len(ms.train_faces) == 40 and len(ms.validation_faces) == 6
    V = ms.validation_faces[0]
    ours = ms.edit("ours-local", V, {"NB": -2.0})
    glob = ms.edit("global", V, {"NB": -2.0})
    assert ours["locality"] == 0.0 < glob["locality"]  # the global PCA leaks out of the nose
    assert abs(ours["achieved"]["NB"] + 2.0) < 0.02
    with pytest.raises(partface.Error, match="outside the train range"):
        ms.edit("global", V, {"NB": 3.0})
    with pytest.raises(partface.Error):
        ms.edit("splocs-local", V, {"NB": -2.0})  # not built
    with pytest.raises(ValueError, match="protocol"):
        ms.edit("global", V, {"NB": -2.0}, protocol="sideways")
    # The example script's table is the command's for the same edits.
    out = tmp_path / "loc.png"
    example = pathlib.Path(__file__).resolve().parents[1] / "examples" / "locality_per_method.py"
    import sys
    argv = sys.argv
    try:
        sys.argv = [str(example), str(model_path), str(manifest), "--count", "12", "--methods", ",".join(names),
                    "--out", str(out)]
        runpy.run_path(str(example), run_name="__main__")
    finally:
        sys.argv = argv
    assert out.stat().st_size > 10000
    cli("experiment", "random-edits", model_path, manifest, "--count", 12, "--protocol", "open", "--methods",
        ",".join(names), "--out", tmp_path / "cli", "--quiet")
    assert out.with_suffix(".csv").read_text() == (tmp_path / "cli" / "fig15_random_edits_summary.csv").read_text()


def test_a_model_built_in_python_equals_the_commands(model_path, cli, tmp_path):
    manifest = model_path.parent / "faces" / "manifest.csv"
    rows = [line.split(",") for line in manifest.read_text().splitlines() if line and not line.startswith("#")]
    rows = [r for r in rows if r[-1] in ("train", "validation")]
    faces = {"train": [], "validation": []}
    F = None
    for r in rows:
        V, F = partface.read_mesh(manifest.parent / r[0])
        faces[r[-1]].append(V)  # sample-ict writes mm (the manifest's unit line)
    assert "# unit: mm" in manifest.read_text()
    notes = []
    m = partface.build(faces["train"], faces["validation"], F, str(SOURCE / "scans" / "ict" / "mask.json"),
                       str(SOURCE / "scans" / "ict" / "landmarks.json"), note=notes.append)
    assert any("eigenvector selection done" in n for n in notes), notes
    c = partface.Model.load(str(model_path))
    assert m.selected == c.selected and m.measurements == c.measurements
    m.save(str(tmp_path / "py.h5"))
    again = partface.Model.load(str(tmp_path / "py.h5"))
    np.testing.assert_array_equal(again.reference[0], c.reference[0])
    # The alignment and the part PCAs' weighting follow dge unless given, as the command's flags.
    assert (m.alignment, m.pca_weighting) == ("face-parts", "area")
    mask = str(SOURCE / "scans" / "ict" / "mask.json")
    plain = partface.build(faces["train"], faces["validation"], F, mask, align="every-vertex", pca="vertex")
    assert (plain.alignment, plain.pca_weighting) == ("every-vertex", "vertex")
    assert plain.part("nose")["weights"].shape == (0,)
    with pytest.raises(partface.Error, match="'volume' is no error weighting"):
        partface.build(faces["train"], faces["validation"], F, mask, pca="volume")


def test_a_parts_pca_and_the_blend_of_its_weights(model_path):
    m = partface.Model.load(str(model_path))
    V, _ = m.reference
    nose = m.part("nose")
    k = m.eigenvectors["nose"]
    assert nose["basis"].shape == (k, len(nose["domain"]), 3) and nose["variance"].shape == (k,)
    B = nose["basis"].reshape(k, -1)
    # The default model's part PCAs are area-weighted: the eigenvectors orthonormal in that inner product.
    assert m.pca_weighting == "area" and nose["weights"].shape == (len(nose["domain"]),)
    Wn = np.repeat(nose["weights"], 3)
    np.testing.assert_allclose(B @ (Wn * B).T, np.eye(k), atol=1e-9)
    assert np.abs(B @ B.T - np.eye(k)).max() > 1e-3  # not in the Euclidean one
    assert np.all(np.diff(nose["variance"]) <= 0)
    # The blend of a face's own projections (the selected eigenvectors) is its reconstruction: an edited
    # face, rigidly aligned to the mean (Kabsch, weighted as the model aligns: on the face parts by vertex
    # area) as reconstruct() aligns it, projected part by part.
    W = m.edit(V, {"NB": -2.0, "LL": 4.0}).written @ np.array([[1, 0, 0], [0, 0.96, -0.28], [0, 0.28, 0.96]]).T
    assert m.alignment == "face-parts"
    w = m.alignment_weights
    assert w.shape == (len(V),) and np.all(w[m.labels == partface.part_names().index("mask")] == 0)
    cw, cv = (w[:, None] * W).sum(0) / w.sum(), (w[:, None] * V).sum(0) / w.sum()
    P, Q = W - cw, V - cv
    U, _, Vt = np.linalg.svd(P.T @ (w[:, None] * Q))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = (U @ D @ Vt).T
    aligned = P @ R.T + cv
    weights = {}
    for name in partface.part_names():
        p = m.part(name)
        off = (p["weights"][:, None] * (aligned[p["domain"]] - p["mean"])).ravel()
        b = p["basis"].reshape(len(p["variance"]), -1) @ off
        weights[name] = b[: m.selected[name]]
    back = (m.blend(weights) - cv) @ R + cw  # the model's frame -> W's
    np.testing.assert_allclose(back, m.reconstruct(W)["V"], atol=1e-6)
    assert np.abs(m.blend({}) - m.blend(weights)).max() > 0.5  # the means alone are another face
    with pytest.raises(ValueError, match="eigenvectors"):
        m.blend({"nose": np.zeros(k + 1)})


def test_measure_with_a_landmark_file_is_the_models(model_path):
    m = partface.Model.load(str(model_path))
    V, _ = m.reference
    assert partface.measure(V, str(SOURCE / "scans" / "ict" / "landmarks.json")) == m.measure(V)
    with pytest.raises(ValueError, match="vertices"):
        partface.measure(V[:10].copy(), str(SOURCE / "scans" / "ict" / "landmarks.json"))


def test_a_scan_in_another_pose_registers_onto_the_template(model_path):
    m = partface.Model.load(str(model_path))
    V, F = m.reference
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    scan = V @ R.T + np.array([5.0, -20.0, 40.0])
    r = partface.register(m, scan, F)
    assert r["refusal"] == "" and r["matched_share"] > 0.9 and r["median_mm"] < 0.5
    np.testing.assert_allclose(r["pose"][:3, :3], R, atol=0.02)
    # The scan is the template itself, moved: the registration lands every vertex on its own copy.
    assert np.all(np.isfinite(r["distance_mm"]))
    assert np.linalg.norm(r["V"] - scan, axis=1).max() < 1e-6
    with pytest.raises(partface.Error):
        partface.register(m, np.zeros((3, 3)), np.array([[0, 1, 2]]))

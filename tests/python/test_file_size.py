"""A results file's size is its data: for wide runs (64 UAVs: 9,000 columns;
5,000 obstacles: 10,000 /params columns) the file is at most twice its raw
data plus 1 KiB per object (a dataset's header and chunk index), and `info`
reads it. Before the `run` scale was attached in one pass into 64 KiB
metadata blocks, the 64-UAV file of 1 MB of data was 130 MB and the
5,000-obstacle one 55 MB (docs/FILE_FORMAT.md "Size")."""
import json
import os
import subprocess

import h5py
import pytest

SLUNG = os.environ.get("SLUNG_BINARY")


def slung(*args):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    return subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=300)


def raw_and_objects(path):
    raw, objects = 0, 0
    with h5py.File(path, "r") as f:
        def visit(_name, obj):
            nonlocal raw, objects
            objects += 1
            if isinstance(obj, h5py.Dataset):
                raw += obj.id.get_storage_size()
        f.visititems(visit)
    return raw, objects


WIDE = {
    "uavs_64": {"n_uav": 64, "plant": {"load": {"cable_length": 11}}, "control": {"apf": {"rho_obs": 25}},
                "integration": {"t_end": 1}},
    "obstacles_5000": {"obstacles": [{"center": [100 + 3 * (i % 100), 100 + 3 * (i // 100), 50], "radius": 0.5}
                                     for i in range(5000)],
                       "integration": {"t_end": 0.2}},
}


@pytest.mark.parametrize("name", sorted(WIDE))
def test_a_wide_file_is_its_data(tmp_path, name):
    scenario = tmp_path / (name + ".json")
    scenario.write_text(json.dumps(WIDE[name]))
    out = tmp_path / (name + ".h5")
    p = slung("sim", scenario, "-o", out)
    assert p.returncode == 0, p.stdout + p.stderr
    raw, objects = raw_and_objects(out)
    size = os.path.getsize(out)
    bound = 2 * raw + 1024 * objects
    assert size <= bound, "%s: %d bytes for %d bytes of data in %d objects (bound %d)" % (
        name, size, raw, objects, bound)
    p = slung("info", out)
    assert p.returncode == 0 and "columns:" in p.stdout, p.stdout + p.stderr

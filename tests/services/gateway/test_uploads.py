"""An uploaded map YAML finds its image among the files uploaded with it, by the image's own name.

Real map YAMLs name their image relative to themselves, into a folder, or by an absolute path on
the machine that wrote them; the upload is flat, so each names the uploaded file of that name.
Nothing outside the request's folder is read.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from fastapi import UploadFile

from services.gateway.uploads import uploads
from shared.errors import FormatError
from shared.maps.ros import load_ros_map
from shared.sites.depot import DEPOT_DIR

YAML = "image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n"


def _file(name: str, data: bytes) -> UploadFile:
    return UploadFile(io.BytesIO(data), filename=name)


@pytest.mark.parametrize("image", ["depot.pgm", "./depot.pgm", "maps/depot.pgm", "/home/owner/maps/depot.pgm"])
def test_the_yaml_image_is_the_uploaded_file_of_its_name(image: str) -> None:
    with uploads() as up:
        up.add("map[0]", _file("site.yaml", YAML.format(image=image).encode()))
        up.add("map[1]", _file("depot.pgm", (DEPOT_DIR / "depot.pgm").read_bytes()))
        grid = up.grid("site.yaml")
    assert np.array_equal(grid.cells, load_ros_map(DEPOT_DIR / "depot.yaml").cells) and grid.name == "site"


@pytest.mark.parametrize("image", ["other.pgm", "/srv/site.yaml", "site.yaml"])
def test_an_image_not_uploaded_is_refused_naming_what_was(image: str) -> None:
    with uploads() as up:
        up.add("map[0]", _file("site.yaml", YAML.format(image=image).encode()))
        up.add("map[1]", _file("depot.pgm", (DEPOT_DIR / "depot.pgm").read_bytes()))
        with pytest.raises(FormatError) as err:
            up.grid("site.yaml")
    assert (err.value.path, err.value.location) == ("site.yaml", "image")
    assert err.value.expected == "the name of an image file uploaded with it (uploaded: depot.pgm)"
    assert err.value.got == repr(image.rsplit("/", 1)[-1])

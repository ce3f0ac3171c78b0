import pytest
from django.core.exceptions import ValidationError

from nodes.eui import normalize_eui


@pytest.mark.parametrize(
    "spelling",
    [
        "70b3d57ed0000102",
        "70B3D57ED0000102",
        "70-B3-D5-7E-D0-00-01-02",
        "70:b3:d5:7e:d0:00:01:02",
        "70b3 d57e d000 0102",
        " 70b3d57ed0000102 ",
        "0x70B3D57ED0000102",
    ],
)
def test_it_accepts_an_eui_in_any_usual_spelling(spelling):
    assert normalize_eui(spelling) == "70b3d57ed0000102"


@pytest.mark.parametrize("bad", ["", "70b3d57ed000010", "70b3d57ed00001023", "70b3d57ed000010g", "hello", None, 7])
def test_it_rejects_what_is_not_an_eui_64(bad):
    with pytest.raises(ValidationError):
        normalize_eui(bad)

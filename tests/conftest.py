import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402


@pytest.fixture(scope="module")
def plant():
    """LOLA alone in a finalized continuous MultibodyPlant (kinematics for the IK tests)."""
    from pydrake.multibody.plant import MultibodyPlant

    from lola.robot.model import add_lola

    p = MultibodyPlant(0.0)
    add_lola(p)
    p.Finalize()
    return p

"""The one integration the ranks of a distributed render agree on
(tetsprite.distributed.pipeline._agreed_integration; no MPI needed: a
stand-in communicator gathers what the other ranks said)."""

from types import SimpleNamespace

import pytest

from tetsprite.distributed.pipeline import _agreed_integration


class _Gather:
    """allgather: this rank's value followed by the other ranks'."""

    def __init__(self, others):
        self.others = others

    def allgather(self, value):
        return [value, *self.others]


def _made(integration, reason=None):
    """(renderer, scene) of a rank whose scene took ``integration`` for ``reason``."""
    error = None if reason is None else {"reason": reason}
    return None, SimpleNamespace(integration=integration, integration_choice=error)


SPEED, ACCURACY, TABLE = ("pieces", "speed"), ("pieces", "accuracy"), ("table", "accuracy")


@pytest.mark.parametrize("mine, others, agreed", [
    (_made(*SPEED), [TABLE], "table"),                  # the pieces only for speed: the table
    (_made(*SPEED), [SPEED, SPEED], "pieces"),          # every rank took them for speed
    (_made(*SPEED), [ACCURACY], "pieces"),              # a rank whose table is off
    (_made(*TABLE), [("pieces", "table too large")], "pieces"),
    (_made("pieces"), [("table", None)], "pieces"),     # the pieces asked for
    (_made("table"), [("table", None)], "table"),
    (None, [TABLE, None], "table"),                     # ranks without cells have no say
    (None, [SPEED], "pieces"),
    (None, [None], None),
])
def test_the_ranks_agree_on_one_integration(mine, others, agreed):
    assert _agreed_integration(_Gather(others), mine) == agreed

"""MotionError: a motion that cannot be planned, naming the end-effector and the cause."""

from __future__ import annotations

from collections.abc import Sequence

from mhandling.errors import MhandlingError


class MotionError(MhandlingError):
    """A motion cannot be planned: a start or goal in collision or outside the limits, no path
    within the time budget, or a request that does not fit the scene.

    Attributes:
        ee: The end-effector the motion was for.
        cause: What went wrong, in words.
        contacts: The contacts (or obstacles) found, when a state is in collision.
    """

    def __init__(self, ee: str, cause: str, contacts: Sequence[str] = ()) -> None:
        self.ee = ee
        self.cause = cause
        self.contacts = tuple(contacts)
        text = f"{ee}: {cause}"
        if self.contacts:
            shown = ", ".join(self.contacts[:5])
            more = f" and {len(self.contacts) - 5} more" if len(self.contacts) > 5 else ""
            text += f" ({shown}{more})"
        super().__init__(text)

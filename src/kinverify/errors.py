"""The exceptions of kinverify.

Every error a user can cause by bad input is a :class:`KinverifyError`; the
concrete ones also subclass the builtin they refine (``ValueError``), so code
that does not know kinverify still catches them. Each carries its data as
attributes and a one-line message that names the value and the limit: the CLI
prints that line and exits with code 2.
"""

from __future__ import annotations

__all__ = [
    "DatasetError",
    "DeviceFileError",
    "InvalidInputError",
    "KinverifyError",
    "SingularPostureError",
    "StrokeLimitError",
    "UnreachableError",
]


class KinverifyError(Exception):
    """Base class of every error kinverify raises on bad input."""


class DeviceFileError(KinverifyError, ValueError):
    """A device file or geometry value is malformed or physically meaningless.

    The message reads ``"<source>: <key> = <value>: <detail>"``.

    Attributes
    ----------
    key : str
        The offending key, dotted as in the TOML file (``"geometry.R"``); a field name for a
        geometry built in code; ``""`` when the whole file is at fault.
    value : object
        The value found for it (``None`` when missing).
    source : str
        The file, or ``"<geometry>"`` for a geometry built in code.
    detail : str
        What is wrong, in words.
    """

    def __init__(self, detail: str, *, key: str, value: object, source: str) -> None:
        where = f"{key} = {value!r}: " if key and value is not None else (f"{key}: " if key else "")
        super().__init__(f"{source}: {where}{detail}")
        self.key = key
        self.value = value
        self.source = source
        self.detail = detail


class InvalidInputError(KinverifyError, ValueError):
    """An input array holds NaN or infinity, or has a shape that does not broadcast.

    Attributes
    ----------
    name : str
        The argument's name.
    index : tuple of int or None
        Index of the first offending element, if any.
    """

    def __init__(self, message: str, *, name: str, index: tuple[int, ...] | None = None) -> None:
        super().__init__(message)
        self.name = name
        self.index = index


class UnreachableError(KinverifyError, ValueError):
    """A posture the mechanism cannot take: a target outside its reach.

    Attributes
    ----------
    point : tuple of float
        The offending input, e.g. ``(x, z)`` in mm, or ``(r1, r2)``.
    limit : str
        The violated limit in words, e.g. ``"|OC| <= R + L = 350 mm"``.
    excess : float
        By how much the limit is exceeded (mm), always positive.
    index : tuple of int
        Index of the first offending element in a batch (``()`` for a scalar).
    count : int
        How many elements of the batch violate a limit.
    """

    def __init__(
        self,
        message: str,
        *,
        point: tuple[float, ...],
        limit: str,
        excess: float,
        index: tuple[int, ...] = (),
        count: int = 1,
    ) -> None:
        super().__init__(message)
        self.point = point
        self.limit = limit
        self.excess = excess
        self.index = index
        self.count = count


class StrokeLimitError(UnreachableError):
    """A posture that needs an actuator outside its stroke.

    Attributes
    ----------
    actuator : int
        1 (left-right, r1) or 2 (up-down, r2).
    length : float
        The actuator length the posture needs, mm.
    """

    def __init__(self, message: str, *, actuator: int, length: float, **kwargs: object) -> None:
        super().__init__(message, **kwargs)  # type: ignore[arg-type]
        self.actuator = actuator
        self.length = length


class SingularPostureError(KinverifyError, ValueError):
    """A rate was requested at a posture where the Jacobian cannot be inverted.

    Attributes
    ----------
    condition_number : float
        The condition number of the Jacobian at the first offending posture.
    limit : float
        The largest condition number accepted.
    index : tuple of int
        Index of the first offending posture in a batch.
    """

    def __init__(
        self, message: str, *, condition_number: float, limit: float, index: tuple[int, ...] = ()
    ) -> None:
        super().__init__(message)
        self.condition_number = condition_number
        self.limit = limit
        self.index = index


class DatasetError(KinverifyError, ValueError):
    """A measurement file that cannot be used as it is.

    The message reads ``"<file>, line <n>, column <name>: <detail>"``.

    Attributes
    ----------
    path : str
    line : int or None
        1-based line in the file (comments included).
    column : str or None
    """

    def __init__(self, detail: str, *, path: str, line: int | None = None,
                 column: str | None = None) -> None:
        where = path + (f", line {line}" if line else "") + (f", column {column}" if column else "")
        super().__init__(f"{where}: {detail}")
        self.path, self.line, self.column, self.detail = path, line, column, detail

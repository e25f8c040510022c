"""The building blocks of the experiment schema: the value types of its fields (numbers
that refuse booleans, inf and nan), the strict base of every section, the pattern of a
coupling group's name, and the model inside a field's annotation."""

from __future__ import annotations

import re
import types
from typing import Annotated, Any, Union, get_args, get_origin

import pydantic
from pydantic import AllowInfNan, BaseModel, BeforeValidator, ConfigDict


def _no_bool(value: Any) -> Any:
    """Refuse YAML booleans where a number is expected (pydantic would read true as 1)."""
    if isinstance(value, bool):
        raise ValueError(
            "expected a number, got a boolean (YAML reads yes/no/on/off/true/false as booleans)"
        )
    return value


# Numbers of the schema: an int is accepted for a float; a boolean, a string, inf or nan is not.
Number = Annotated[float, BeforeValidator(_no_bool), pydantic.Strict(), AllowInfNan(False)]
Integer = Annotated[int, BeforeValidator(_no_bool), pydantic.Strict()]
Flag = Annotated[bool, pydantic.Strict()]
# A coupling group's name: it addresses the group in --set and sweep keys.
GROUP_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")


class Strict(BaseModel):
    """Base of every schema section: unknown keys are errors, values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


def unwrap_model(annotation: Any) -> Any:
    """The BaseModel (or dict/list type) inside Optional[...] / Union annotations."""
    origin = get_origin(annotation)
    if origin in (Union, types.UnionType):
        for arg in get_args(annotation):
            if arg is not type(None):
                return unwrap_model(arg)
    return annotation

"""Identification: fit uncertain parameters to measured responses, and validate the fit.

Read measured data (:func:`read_data`, :func:`data_from_dataframe`), pair each response
with its configuration in a :class:`FitSet`, name the :class:`FreeParameter` s and call
:func:`fit`; check the fitted model on held-out data with :func:`validate`.
"""

from __future__ import annotations

from .data import CHANNELS, DataError, MeasuredData, data_from_dataframe, noise_level, read_data
from .estimate import FitOptions, FitResult, ParameterEstimate, Validation, fit, validate
from .params import FitError, FreeParameter, parse_free
from .problem import FitSet
from .quality import ChannelQuality, Consistency

__all__ = [
    "CHANNELS", "ChannelQuality", "Consistency", "DataError", "FitError", "FitOptions", "FitResult", "FitSet",
    "FreeParameter", "MeasuredData", "ParameterEstimate", "Validation", "data_from_dataframe", "fit",
    "noise_level", "parse_free", "read_data", "validate",
]

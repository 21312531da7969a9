"""An output folder written whole or not at all, shared by ``lasersim episode`` and ``lasersim train``.

The implementation is the core's :func:`lasersim.output_folder.staged_output_folder` (also used by
``lasersim experiment``); this module keeps its import path in the envs layer.
"""

from lasersim.output_folder import staged_output_folder

__all__ = ["staged_output_folder"]

r"""A heightfield drawn as tiles of display lists, so that a write re-sends only the tiles it changed.

MuJoCo draws heightfield ``id`` by calling the display list ``context.baseHField + id``, and
``mjr_uploadHField`` rebuilds that list whole from immediate-mode calls (about 25 ms for the
101 x 101 work patch on llvmpipe, every pulse). :class:`TiledHeightfield` fills that list instead
with calls to one list per tile of :data:`TILE` x :data:`TILE` cells (neighbouring tiles share
their edge nodes), and :meth:`TiledHeightfield.upload` rebuilds only the tiles a write touched.

A tile is drawn from :func:`surface_mesh`: its nodes at MuJoCo's positions (local
:math:`x = s_0 (2c/(n_c - 1) - 1)`, :math:`y = s_1 (2r/(n_r - 1) - 1)`, :math:`z = s_2\,\text{data}`),
one normal per node (:func:`node_normals`, central differences: smooth shading of the crater
walls, where MuJoCo shades each triangle flat), as one triangle strip (:func:`strip_indices`)
that splits each cell along the diagonal from node (r, c) to (r + 1, c + 1) as MuJoCo does.
A node's normal reads its neighbours, so a write re-sends the tiles within one node of the
nodes it changed (:func:`touched_tiles`; unchanged nodes of the window are not re-sent). Only
the top surface is drawn: the work patch's sides and bottom lie inside the tissue block, under
its twin. On llvmpipe the 101 x 101 patch is sent whole in about a third of ``mjr_uploadHField``'s time.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lasersim.errors import ParameterError
from lasersim.grid_window import unit_window

TILE = 16
"""Cells per tile side."""


def node_normals(z: np.ndarray, dx: float, dy: float) -> np.ndarray:
    r"""Unit normals (rows, cols, 3) of a surface sampled at (rows, cols) nodes: :math:`(-z_x, -z_y, 1) / \|\cdot\|`.

    The slopes are ``np.gradient``'s: central differences inside, one-sided at the edges; ``dx``,
    ``dy`` the node spacings along columns (x) and rows (y), m.
    """
    slope_y, slope_x = np.gradient(z, dy, dx)
    normals = np.stack([-slope_x, -slope_y, np.ones_like(z)], axis=-1)
    return normals / np.linalg.norm(normals, axis=-1, keepdims=True)


def _tile_nodes(index: int, nodes: int) -> slice:
    return slice(index * TILE, min((index + 1) * TILE, nodes - 1) + 1)


def strip_indices(index: np.ndarray) -> np.ndarray:
    """One triangle strip over a (rows, cols) grid of vertex indices, rows joined by degenerate triangles.

    Row pair (r, r + 1) contributes (r + 1, c), (r, c) for c = 0 .. cols - 1: the cells' triangles
    (r + 1, c), (r, c), (r + 1, c + 1) and (r, c), (r, c + 1), (r + 1, c + 1), split along the
    diagonal (r, c)-(r + 1, c + 1), counter-clockwise seen from +z when rows run along +y and
    columns along +x. Each pair has an even count, so the joins (the pair's last index and the
    next pair's first, repeated) keep the winding.
    """
    pairs = np.stack([index[1:], index[:-1]], axis=-1).reshape(index.shape[0] - 1, -1)
    joined = np.concatenate([pairs[:, :1], pairs, pairs[:, -1:]], axis=1).ravel()
    return np.ascontiguousarray(joined[1:-1], dtype=np.uint32)


def surface_mesh(block: np.ndarray, size: np.ndarray, rows: slice, cols: slice) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and normals of the nodes ``rows`` x ``cols`` of a heightfield (module docstring).

    Args:
        block: (nrow, ncol) normalised elevations (``model.hfield_data`` of the field).
        size: The field's ``hfield_size`` (half x, half y, elevation scale, base), m.
        rows, cols: Unit-step node ranges within the block.

    Returns:
        (rows, cols, 3) float32 local vertices, m, and (rows, cols, 3) float32 unit normals; the
        normals read one node beyond the ranges, so they are those of the whole field.
    """
    nrow, ncol = block.shape
    dx, dy = 2 * size[0] / (ncol - 1), 2 * size[1] / (nrow - 1)
    halo = [slice(max(s.start - 1, 0), min(s.stop + 1, n)) for s, n in ((rows, nrow), (cols, ncol))]
    z = size[2] * block[halo[0], halo[1]].astype(np.float64)
    inner = (slice(rows.start - halo[0].start, rows.stop - halo[0].start),
             slice(cols.start - halo[1].start, cols.stop - halo[1].start))
    normals = node_normals(z, dx, dy)[inner]
    grid_x, grid_y = np.meshgrid(-size[0] + dx * np.arange(cols.start, cols.stop),
                                 -size[1] + dy * np.arange(rows.start, rows.stop))
    vertices = np.stack([grid_x, grid_y, z[inner]], axis=-1)
    return vertices.astype(np.float32), normals.astype(np.float32)


def touched_tiles(window: tuple[slice, slice], shape: tuple[int, int]) -> tuple[range, range]:
    """Tile rows and columns that hold a node within one node of ``window`` (unit-step node slices of ``shape``)."""
    spans = []
    for span, nodes in zip(window, shape):
        start, stop, _ = span.indices(nodes)
        count = -(-(nodes - 1) // TILE)
        if start >= stop:
            spans.append(range(0))
            continue
        low, high = max(start - 1, 0), min(stop, nodes - 1)  # nodes low .. high (inclusive)
        # tile i holds nodes i TILE .. (i + 1) TILE: node k lies in tiles ceil(k / TILE) - 1 .. floor(k / TILE)
        spans.append(range(max(-(-low // TILE) - 1, 0), min(high // TILE, count - 1) + 1))
    return spans[0], spans[1]


class TiledHeightfield:
    """Heightfield ``hfield_id`` of ``model`` drawn in a GL context as tiles (module docstring).

    Made in the context (current), it takes over MuJoCo's list of the field and sends every tile;
    ``mjr_uploadHField`` of the field afterwards would put MuJoCo's whole list back.

    Args:
        model: Compiled model (its ``hfield_data`` is read at each upload).
        context: The GL context's :class:`mujoco.MjrContext`, current.
        hfield_id: The heightfield.
    """

    def __init__(self, model: mujoco.MjModel, context: mujoco.MjrContext, hfield_id: int) -> None:
        from OpenGL import GL

        if not 0 <= hfield_id < model.nhfield:
            raise ParameterError(f"hfield_id {hfield_id} out of range (model has {model.nhfield})")
        self._model, self._id = model, int(hfield_id)
        self.shape = (int(model.hfield_nrow[hfield_id]), int(model.hfield_ncol[hfield_id]))
        self.tiles = tuple(-(-(n - 1) // TILE) for n in self.shape)
        self._base = int(GL.glGenLists(self.tiles[0] * self.tiles[1]))
        if self._base <= 0:
            raise ParameterError("could not allocate the heightfield's display lists")
        GL.glNewList(context.baseHField + self._id, GL.GL_COMPILE)
        GL.glCallLists(np.arange(self.tiles[0] * self.tiles[1], dtype=np.uint32) + np.uint32(self._base))
        GL.glEndList()
        self._sent = np.empty(self.shape, np.float32)  # the elevations the tiles were last made of
        self.upload()

    def upload(self, window: tuple[slice, slice] | None = None) -> int:
        """Re-send the tiles within one node of a node of ``window`` that changed since it was last sent.

        Args:
            window: (row slice, column slice) of unit-step slices of the field's nodes that may have
                been written; None: send every tile.

        Returns:
            How many tiles were sent.

        Raises:
            ParameterError: a window that is not two unit-step slices.
        """
        from OpenGL import GL

        model, start = self._model, int(self._model.hfield_adr[self._id])
        block = model.hfield_data[start : start + self.shape[0] * self.shape[1]].reshape(self.shape)
        if window is None:
            changed = (slice(0, self.shape[0]), slice(0, self.shape[1]))
        else:
            spans = unit_window(window, self.shape)
            rows, cols = np.nonzero(block[spans[0], spans[1]] != self._sent[spans[0], spans[1]])
            if rows.size == 0:
                return 0
            changed = (slice(spans[0].start + rows.min(), spans[0].start + rows.max() + 1),
                       slice(spans[1].start + cols.min(), spans[1].start + cols.max() + 1))
        tile_rows, tile_cols = touched_tiles(changed, self.shape)
        region = (slice(tile_rows.start * TILE, _tile_nodes(tile_rows.stop - 1, self.shape[0]).stop),
                  slice(tile_cols.start * TILE, _tile_nodes(tile_cols.stop - 1, self.shape[1]).stop))
        vertices, normals = surface_mesh(block, model.hfield_size[self._id], *region)
        index = np.arange(vertices.shape[0] * vertices.shape[1], dtype=np.uint32).reshape(vertices.shape[:2])
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, 0)
        GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
        GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
        try:
            GL.glVertexPointer(3, GL.GL_FLOAT, 0, vertices.reshape(-1, 3))
            GL.glNormalPointer(GL.GL_FLOAT, 0, normals.reshape(-1, 3))
            for i in tile_rows:
                for j in tile_cols:
                    nodes = [_tile_nodes(k, n) for k, n in ((i, self.shape[0]), (j, self.shape[1]))]
                    strip = strip_indices(index[nodes[0].start - region[0].start : nodes[0].stop - region[0].start,
                                                nodes[1].start - region[1].start : nodes[1].stop - region[1].start])
                    GL.glNewList(self._base + i * self.tiles[1] + j, GL.GL_COMPILE)
                    GL.glDrawElements(GL.GL_TRIANGLE_STRIP, strip.size, GL.GL_UNSIGNED_INT, strip)
                    GL.glEndList()
        finally:
            GL.glDisableClientState(GL.GL_NORMAL_ARRAY)
            GL.glDisableClientState(GL.GL_VERTEX_ARRAY)
        self._sent[region] = block[region]
        return len(tile_rows) * len(tile_cols)

"""Headless rendering: one OpenGL context per process, RGB + depth in one pass, geom ids in another.

``mujoco.Renderer`` ties its (slow to create) OpenGL context to one model. Scenes each compile
a new model, so :class:`SceneRenderer` keeps the GL context for the life of the process and
only rebuilds MuJoCo's per-model render context (textures, meshes) when the model changes.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless by default; must be set before mujoco's GL import

import numpy as np

MAX_SCENE_GEOMS = 2000  # visual geoms MuJoCo may collect per frame


class SceneRenderer:
    """Renders a model's fixed camera at ``width`` x ``height``; reuse it for every scene."""

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = width, height
        self._gl = None
        self._context = None
        self._model = None
        self._scene = None
        self._option = None

    @property
    def model(self):
        """The model last passed to :meth:`load` (None before the first)."""
        return self._model

    # ---- lifetime -----------------------------------------------------------------------
    def _ensure_gl(self) -> None:
        if self._gl is None:
            from mujoco import gl_context

            self._gl = gl_context.GLContext(self.width, self.height)
        self._gl.make_current()

    def load(self, model) -> None:
        """Upload ``model``'s textures and meshes (replacing the previous model's)."""
        import mujoco

        self._ensure_gl()
        if self._context is not None:
            self._context.free()
            self._context = None
        if model.vis.global_.offwidth < self.width or model.vis.global_.offheight < self.height:
            raise ValueError("the model's offscreen buffer is smaller than the renderer's image size")
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._model = model
        self._scene = mujoco.MjvScene(model, maxgeom=MAX_SCENE_GEOMS)
        self._option = mujoco.MjvOption()

    def close(self) -> None:
        if self._context is not None and self._gl is not None:
            self._gl.make_current()
            self._context.free()
        self._context = None
        if self._gl is not None:
            self._gl.free()
        self._gl = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: the GL library may already be gone
            pass

    # ---- rendering ----------------------------------------------------------------------
    def render(self, data, camera_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8, z-depth (H, W) float32 metres, geom id per pixel (H, W) int32 (-1 none)."""
        import mujoco

        if self._model is None:
            raise RuntimeError("SceneRenderer.render called before load(model)")
        self._gl.make_current()
        model, scene, ctx = self._model, self._scene, self._context
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        camera.fixedcamid = camera_id
        rect = mujoco.MjrRect(0, 0, self.width, self.height)
        mujoco.mjv_updateScene(model, data, self._option, None, camera, mujoco.mjtCatBit.mjCAT_ALL.value, scene)

        rgb = np.empty((self.height, self.width, 3), np.uint8)
        raw_depth = np.empty((self.height, self.width), np.float32)
        mujoco.mjr_render(rect, scene, ctx)
        mujoco.mjr_readPixels(rgb, None, rect, ctx)

        # Segmentation: every geom drawn unlit in a colour encoding (its index in scene.geoms) + 1.
        flags = scene.flags.copy()
        scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        try:
            ids_rgb = np.empty((self.height, self.width, 3), np.uint8)
            mujoco.mjr_render(rect, scene, ctx)
            mujoco.mjr_readPixels(ids_rgb, raw_depth, rect, ctx)
        finally:
            np.copyto(scene.flags, flags)
        seg_id = ids_rgb[..., 0].astype(np.int32) | (ids_rgb[..., 1].astype(np.int32) << 8) | (
            ids_rgb[..., 2].astype(np.int32) << 16)
        geom_of_segid = np.full(scene.ngeom + 1, -1, np.int32)
        for k in range(scene.ngeom):
            g = scene.geoms[k]
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                geom_of_segid[g.segid + 1] = g.objid
        seg_id[seg_id > scene.ngeom] = 0  # blended edge colours (if any) read as background
        geom_ids = geom_of_segid[seg_id]

        # OpenGL reads rows bottom-up.
        return (np.ascontiguousarray(rgb[::-1]), self._linear_depth(raw_depth[::-1]),
                np.ascontiguousarray(geom_ids[::-1]))

    def _linear_depth(self, raw: np.ndarray) -> np.ndarray:
        """Depth-buffer values -> camera z-depth in metres (MuJoCo's reversed-z perspective)."""
        extent = self._model.stat.extent
        near = np.float32(self._model.vis.map.znear * extent)
        far = np.float32(self._model.vis.map.zfar * extent)
        # Same algebra as mujoco.Renderer: undo glFrustum with the reversed-z remap.
        c = np.float32(-0.5) * (-(far + near) / (far - near)) - np.float32(0.5)
        d = np.float32(-0.5) * (-(np.float32(2) * far * near) / (far - near))
        return (d / (raw.astype(np.float64) + c)).astype(np.float32)

"""The PyBullet side of an episode: bodies built from a layout, the robot, and the cameras.

PyBullet (DIRECT mode, TinyRenderer) renders the ego camera's RGB, depth and segmentation;
every body carries a semantic label and an instance id (its body id). The top-down view is
drawn with OpenCV from the layout, which is faster and clearer than a second render.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
import pybullet as pb
import pybullet_data

from envs.layout import SceneLayout
from envs.pedestrians import PEDESTRIAN_RADIUS

__all__ = ["EgoCamera", "World"]

PERSON_SIZE = (0.36, 0.5, 1.7)
TERRAIN_ID_BASE = 100_000
GROUND_ID = TERRAIN_ID_BASE - 1
"""Segmentation id of bare ground (no terrain patch); terrain patch k has TERRAIN_ID_BASE + k."""
GROUND_LIGHT = 239.0 / 255.0
"""TinyRenderer's constant diffuse light on an upward face (measured on a white box)."""
"""Instance ids of terrain patches in the segmentation (bodies keep their PyBullet ids)."""
PERSON_COLORS = [
    (0.75, 0.3, 0.3, 1),
    (0.25, 0.35, 0.7, 1),
    (0.3, 0.55, 0.35, 1),
    (0.8, 0.65, 0.3, 1),
    (0.5, 0.4, 0.6, 1),
]


@dataclass(frozen=True)
class EgoCamera:
    """The robot's front camera: a pinhole pitched down, rigidly mounted on the base."""

    width: int = 224
    height: int = 224
    hfov_deg: float = 90.0
    mount_x: float = 0.30
    mount_height: float = 0.55
    pitch_deg: float = 20.0
    near: float = 0.05
    far: float = 30.0

    @property
    def fx(self) -> float:
        return (self.width / 2) / math.tan(math.radians(self.hfov_deg) / 2)

    def intrinsics(self) -> dict[str, float]:
        return {
            "fx": self.fx,
            "fy": self.fx,
            "cx": self.width / 2,
            "cy": self.height / 2,
            "width": self.width,
            "height": self.height,
            "hfov_deg": self.hfov_deg,
        }

    def extrinsics(self) -> dict[str, float]:
        """Body frame x forward, y left, z up; camera pitched down by `pitch_deg`."""
        return {
            "mount_x": self.mount_x,
            "mount_y": 0.0,
            "mount_height": self.mount_height,
            "pitch_deg": self.pitch_deg,
        }


class World:
    """PyBullet client holding one layout's bodies, the robot and the pedestrians' bodies."""

    def __init__(self, layout: SceneLayout, camera: EgoCamera, n_people: int):
        self.layout = layout
        self.camera = camera
        self.client = pb.connect(pb.DIRECT)
        if self.client < 0:
            raise RuntimeError("PyBullet could not start a DIRECT physics client")
        try:
            self._build(layout, camera, n_people)
        except BaseException:
            self.close()
            raise

    def _build(self, layout: SceneLayout, camera: EgoCamera, n_people: int) -> None:
        c = self.client
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
        self.labels: dict[int, str] = {}
        self.names: dict[int, str] = {}
        self.object_ids: list[int] = []
        # The ground is not rendered at all: it is the plane z = 0, so its pixels, depth and
        # terrain mosaic are computed exactly from the camera rays after the render (see
        # `_shade_ground`). TinyRenderer is fill-bound and the ground covers ~60% of the image:
        # drawing it (even as one white box) cost ~40% of the render.
        self.ground = GROUND_ID
        self.labels[self.ground] = layout.ground_label
        self.patch_ids = [TERRAIN_ID_BASE + k for k in range(len(layout.terrain))]
        for k, p in enumerate(layout.terrain):
            self.labels[TERRAIN_ID_BASE + k] = p.label
        self._terrain_raster = _TerrainRaster(layout)
        self._rays = _camera_rays(camera)
        # Optical depth at which each pixel's ray meets the ground (inf: never, or beyond far).
        down = self._rays[:, 2] < -1e-9
        t = np.where(down, camera.mount_height / np.where(down, -self._rays[:, 2], 1.0), np.inf)
        self._ground_t = np.where(t <= camera.far, t, np.inf).astype(np.float32)
        for b in layout.bodies:
            uid = self._body(b)
            self.labels[uid] = b.label
            self.names[uid] = b.name
            self.object_ids.append(uid)
        self.people: list[int] = []
        for i in range(n_people):
            uid = self._box((0, 0, -1000), PERSON_SIZE, 0.0, PERSON_COLORS[i % len(PERSON_COLORS)])
            self.labels[uid] = "person"
            self.people.append(uid)
        self.robot = pb.loadURDF(
            "quadruped/vision60.urdf", [0, 0, 0.45], useFixedBase=True, physicsClientId=c
        )
        for link in range(-1, pb.getNumJoints(self.robot, physicsClientId=c)):
            # Hidden from its own camera (TinyRenderer would draw the legs into the view).
            pb.changeVisualShape(self.robot, link, rgbaColor=[0, 0, 0, 0], physicsClientId=c)
        self.labels[self.robot] = "robot"
        # PyBullet takes the vertical field of view; the intrinsics (square pixels, fx = fy from
        # the horizontal one) give it for a camera that is not square.
        aspect = camera.width / camera.height
        vfov_deg = camera.hfov_deg
        if camera.width != camera.height:
            vfov_deg = math.degrees(2 * math.atan(math.tan(math.radians(camera.hfov_deg) / 2) / aspect))
        self._proj = pb.computeProjectionMatrixFOV(vfov_deg, aspect, camera.near, camera.far)

    # -- building -------------------------------------------------------------------------
    def _box(self, pos, size, yaw, color) -> int:
        vs = pb.createVisualShape(
            pb.GEOM_BOX, halfExtents=[s / 2 for s in size], rgbaColor=list(color), physicsClientId=self.client
        )
        q = pb.getQuaternionFromEuler([0, 0, yaw])
        return pb.createMultiBody(
            0, -1, vs, basePosition=list(pos), baseOrientation=q, physicsClientId=self.client
        )

    def _body(self, b) -> int:
        c = self.client
        q = pb.getQuaternionFromEuler([0, 0, b.yaw])
        if b.shape == "cylinder":
            r, h = b.size
            vs = pb.createVisualShape(
                pb.GEOM_CYLINDER, radius=r, length=h, rgbaColor=list(b.color), physicsClientId=c
            )
            return pb.createMultiBody(
                0, -1, vs, basePosition=[b.x, b.y, h / 2], baseOrientation=q, physicsClientId=c
            )
        sx, sy, sz = b.size
        if not b.parts:
            vs = pb.createVisualShape(
                pb.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2], rgbaColor=list(b.color), physicsClientId=c
            )
            return pb.createMultiBody(
                0, -1, vs, basePosition=[b.x, b.y, sz / 2], baseOrientation=q, physicsClientId=c
            )
        # Several boxes in one body, so all parts share one instance id.
        shapes = [(0.0, 0.0, 0.0, sx, sy, sz), *b.parts]
        vs = pb.createVisualShapeArray(
            shapeTypes=[pb.GEOM_BOX] * len(shapes),
            halfExtents=[[p[3] / 2, p[4] / 2, p[5] / 2] for p in shapes],
            visualFramePositions=[[p[0], p[1], p[2]] for p in shapes],
            rgbaColors=[list(b.color)] * len(shapes),
            physicsClientId=c,
        )
        return pb.createMultiBody(
            0, -1, vs, basePosition=[b.x, b.y, sz / 2], baseOrientation=q, physicsClientId=c
        )

    # -- per step -------------------------------------------------------------------------
    def place(
        self,
        robot_pose: tuple[float, float, float],
        people_xy: np.ndarray,
        people_yaw: np.ndarray,
        visible: np.ndarray,
    ) -> None:
        c = self.client
        x, y, yaw = robot_pose
        pb.resetBasePositionAndOrientation(
            self.robot, [x, y, 0.45], pb.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=c
        )
        for i, uid in enumerate(self.people):
            if i < len(people_xy) and visible[i]:
                pos = [people_xy[i, 0], people_xy[i, 1], PERSON_SIZE[2] / 2]
            else:
                pos = [0.0, 0.0, -1000.0]  # beyond the far plane: costs no pixels
            q = pb.getQuaternionFromEuler([0, 0, float(people_yaw[i]) if i < len(people_yaw) else 0.0])
            pb.resetBasePositionAndOrientation(uid, pos, q, physicsClientId=c)

    def render_ego(self, robot_pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8, metric depth (H, W) float32 along the optical axis, and instance
        ids (H, W) int32 (-1: sky)."""
        cam = self.camera
        x, y, yaw = robot_pose
        p = math.radians(cam.pitch_deg)
        cy, sy = math.cos(yaw), math.sin(yaw)
        eye = [x + cam.mount_x * cy, y + cam.mount_x * sy, cam.mount_height]
        fwd = [cy * math.cos(p), sy * math.cos(p), -math.sin(p)]
        up = [cy * math.sin(p), sy * math.sin(p), math.cos(p)]
        view = pb.computeViewMatrix(eye, [eye[i] + fwd[i] for i in range(3)], up)
        _, _, rgb, depth, seg = pb.getCameraImage(
            cam.width, cam.height, view, self._proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.client
        )
        rgb = np.array(rgb, dtype=np.uint8).reshape(cam.height, cam.width, 4)[..., :3]
        d = np.asarray(depth, dtype=np.float32).reshape(cam.height, cam.width)
        z = cam.far * cam.near / (cam.far - (cam.far - cam.near) * d)
        seg = np.array(seg, dtype=np.int32).reshape(cam.height, cam.width)
        z = np.clip(z, cam.near, cam.far).astype(np.float32)
        self._shade_ground(robot_pose, rgb, z, seg)
        return rgb, z, seg

    def _shade_ground(
        self, robot_pose: tuple[float, float, float], rgb: np.ndarray, z: np.ndarray, seg: np.ndarray
    ) -> None:
        """Draw the ground plane z = 0 into the render, in place: every pixel whose ray meets
        the ground before any rendered surface gets the ground's exact depth, the terrain
        mosaic's colour under TinyRenderer's light, and its patch's instance id."""
        t = self._ground_t
        ground = np.isfinite(t) & ((seg.reshape(-1) < 0) | (z.reshape(-1) > t))
        if not ground.any():
            return
        cam = self.camera
        x, y, yaw = robot_pose
        d = self._rays[ground]
        c, s = math.cos(yaw), math.sin(yaw)
        tg = t[ground]
        bx, by = cam.mount_x + tg * d[:, 0], tg * d[:, 1]
        xy = np.stack([x + c * bx - s * by, y + s * bx + c * by], 1)
        patch = self._terrain_raster.lookup(xy)
        rgb.reshape(-1, 3)[ground] = np.clip(
            GROUND_LIGHT * self._terrain_raster.colors[patch + 1] * 255.0, 0, 255
        ).astype(np.uint8)
        z.reshape(-1)[ground] = tg
        seg.reshape(-1)[ground] = np.where(patch >= 0, TERRAIN_ID_BASE + patch, GROUND_ID).astype(np.int32)

    def close(self) -> None:
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None


class _TerrainRaster:
    """Patch index (-1: bare ground) and colour of the terrain on a fine world grid."""

    def __init__(self, layout: SceneLayout, res: float = 0.05):
        xmin, xmax, ymin, ymax = layout.bounds
        # Patches reaching past the bounds are painted whole: what the camera sees must be what
        # the metric's `terrain_label_at` counts (a scenario may draw a strip wider than its floor).
        for p in layout.terrain:
            r = 0.5 * math.hypot(p.sx, p.sy)
            xmin, xmax = min(xmin, p.x - r), max(xmax, p.x + r)
            ymin, ymax = min(ymin, p.y - r), max(ymax, p.y + r)
        self.x0, self.y0, self.res = xmin, ymin, res
        nx, ny = int(np.ceil((xmax - xmin) / res)), int(np.ceil((ymax - ymin) / res))
        xs = xmin + (np.arange(nx) + 0.5) * res
        ys = ymin + (np.arange(ny) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        self.patch = layout.terrain_patch_at(np.stack([gx.ravel(), gy.ravel()], 1)).reshape(ny, nx)
        self.colors = np.array([layout.ground_color[:3]] + [p.color[:3] for p in layout.terrain], np.float32)

    def lookup(self, xy: np.ndarray) -> np.ndarray:
        ny, nx = self.patch.shape
        j = ((xy[:, 0] - self.x0) / self.res).astype(np.int64)
        i = ((xy[:, 1] - self.y0) / self.res).astype(np.int64)
        inside = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
        out = np.full(len(xy), -1, np.int64)
        out[inside] = self.patch[i[inside], j[inside]]
        return out


def pixel_rays(camera: dict, stride: int = 1) -> np.ndarray:
    """(H/stride, W/stride, 3) body-frame rays (yaw 0; x forward, y left, z up) through the
    centres of every `stride`-th pixel, scaled to unit optical depth, from the plain camera
    data of `info["camera"]` (fx, fy, cx, cy, width, height, pitch_deg)."""
    v, u = np.meshgrid(
        np.arange(0, camera["height"], stride) + 0.5,
        np.arange(0, camera["width"], stride) + 0.5,
        indexing="ij",
    )
    xc = (u - camera["cx"]) / camera["fx"]
    yc = (v - camera["cy"]) / camera["fy"]
    p = math.radians(camera["pitch_deg"])
    c, s = math.cos(p), math.sin(p)
    # camera x (right) = -y_body; camera y (down) = (-s, 0, -c); optical axis = (c, 0, -s)
    return np.stack([-s * yc + c, -xc, -c * yc - s], -1)


def _camera_rays(cam: EgoCamera) -> np.ndarray:
    """(H*W, 3) pixel-centre rays of the ego camera in the body frame at yaw 0."""
    return pixel_rays({**cam.intrinsics(), **cam.extrinsics()}).reshape(-1, 3)


def top_down_frame(layout: SceneLayout, size: int) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    """How `draw_top_down` frames a layout in a (size, size) picture: the map from world
    points (..., 2) to integer pixel (column, row) pairs (K, 2), and the pixels per metre."""
    xmin, xmax, ymin, ymax = layout.bounds
    span = max(xmax - xmin, ymax - ymin) + 2.0
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    s = size / span

    def px(pts: np.ndarray) -> np.ndarray:
        pts = np.asarray(pts, float).reshape(-1, 2)
        return (
            np.stack([(pts[:, 0] - cx) * s + size / 2, size / 2 - (pts[:, 1] - cy) * s], 1)
            .round()
            .astype(np.int32)
        )

    return px, s


def draw_top_down(
    layout: SceneLayout,
    robot_pose: tuple[float, float, float],
    people_xy: np.ndarray,
    path: np.ndarray,
    size: int = 480,
) -> np.ndarray:
    """A top-down picture (size, size, 3) uint8: terrain, bodies, people, robot, goal and path."""
    px, s = top_down_frame(layout, size)

    def rect(x, y, sx, sy, yaw) -> np.ndarray:
        c, sn = math.cos(yaw), math.sin(yaw)
        corners = np.array([[-sx / 2, -sy / 2], [sx / 2, -sy / 2], [sx / 2, sy / 2], [-sx / 2, sy / 2]])
        return px(
            np.stack(
                [x + c * corners[:, 0] - sn * corners[:, 1], y + sn * corners[:, 0] + c * corners[:, 1]], 1
            )
        )

    def bgr(color) -> tuple[int, int, int]:
        return tuple(int(255 * v) for v in color[:3])[::-1]

    img = np.full((size, size, 3), bgr(layout.ground_color), np.uint8)
    for p in layout.terrain:
        cv2.fillPoly(img, [rect(p.x, p.y, p.sx, p.sy, p.yaw)], bgr(p.color))
    for b in layout.bodies:
        if b.shape == "box":
            cv2.fillPoly(img, [rect(b.x, b.y, b.size[0], b.size[1], b.yaw)], bgr(b.color))
        else:
            cv2.circle(img, tuple(px([[b.x, b.y]])[0]), max(1, int(b.size[0] * s)), bgr(b.color), -1)
    if len(path) > 1:
        cv2.polylines(img, [px(path)], False, (255, 255, 0), 2)
    for q in np.asarray(people_xy).reshape(-1, 2):
        cv2.circle(img, tuple(px(q)[0]), max(2, int(PEDESTRIAN_RADIUS * s)), (40, 40, 220), -1)
    g = px([layout.goal])[0]
    cv2.drawMarker(img, tuple(g), (0, 200, 255), cv2.MARKER_STAR, 16, 2)
    cv2.circle(img, tuple(g), int(1.5 * s), (0, 200, 255), 1)
    x, y, yaw = robot_pose
    cv2.fillPoly(img, [rect(x, y, 0.9, 0.5, yaw)], (30, 30, 30))
    tip = px([[x + 0.6 * math.cos(yaw), y + 0.6 * math.sin(yaw)]])[0]
    cv2.line(img, tuple(px([[x, y]])[0]), tuple(tip), (255, 255, 255), 2)
    return img[..., ::-1].copy()

import cv2
import numpy as np

from workbench.geometry import planar_pose, project_points
from workbench.plan.bev import BevConfig

from .conftest import to_world


def test_bev_pixels_land_where_the_camera_sees_that_ground(env1_frame):
    proj = env1_frame.proj
    rig, bh = env1_frame.sim.config.rig, env1_frame.sim.config.robot.body_height
    pts = np.array([[1.5, 0.0], [3.0, 1.0], [2.0, -1.2], [4.5, 2.5]])
    col, row = proj.pixel(pts[:, 0], pts[:, 1])
    p = np.stack([col, row, np.ones_like(col)], 1) @ proj.bev_to_image.T
    uv_bev = p[:, :2] / p[:, 2:]
    t_cam = planar_pose(0, 0, 0, bh) @ rig.t_body_optical(bh)
    uv = project_points(rig.camera(), t_cam, np.column_stack([pts, np.zeros(len(pts))]))
    assert np.abs(uv_bev - uv).max() < 1e-6
    f, l = proj.ground(row, col)
    assert np.allclose(f, pts[:, 0]) and np.allclose(l, pts[:, 1])


def test_geometry_is_the_papers_and_the_robot_sits_at_the_bottom_centre(env1_frame):
    proj = env1_frame.proj
    assert proj.valid.shape == (749, 1476)
    f, l = proj.ground(np.array([748.0]), np.array([737.5]))
    assert abs(f[0]) < 0.01 and abs(l[0]) < 1e-9
    f, _ = proj.ground(np.array([0.0]), np.array([0.0]))
    assert abs(f[0] - 749 / 150) < 0.01
    # The ground under the robot and beside the field of view is not seen; beyond 5 m nothing is.
    assert not proj.valid[-1, 738] and not proj.valid[-1, 0]
    rows, cols = np.nonzero(proj.valid)
    fwd, left = proj.ground(rows, cols)
    assert np.hypot(fwd, left).max() <= BevConfig().max_range_m + 1e-9
    assert 0.8 < fwd.min() < 1.1  # the paper's mount sees the ground from ~0.9 m ahead


def test_bev_shows_the_world_texture(env1_frame):
    """The BEV of a rendered frame matches the world's own texture at the same ground points."""
    fr = env1_frame
    w = fr.sim.world
    rows, cols = np.mgrid[300:700:4, 500:980:4]
    keep = fr.proj.valid[rows, cols]
    rows, cols = rows[keep], cols[keep]
    fwd, left = fr.proj.ground(rows, cols)
    x, y = to_world(fr.pose, fwd, left)
    tr, tc = w.cell(x, y)
    truth = w.texture[tr, tc].astype(float).mean(1)
    seen = fr.bev[rows, cols].astype(float).mean(1)
    assert np.corrcoef(truth, seen)[0, 1] > 0.8


def test_warping_the_first_rows_and_columns_gives_the_whole_warps_pixels_there(env1_frame):
    """`project(rows=, cols=)` is what the closed loop asks for (the rows and columns its cost map's tiles lie in):
    the same bits as the whole BEV's warp there, black elsewhere, for a rendered frame and for noise."""
    from workbench.plan.costmap import cols_used
    from workbench.plan.costmap import CostMapConfig, rows_used, tile_valid_fraction

    proj, cfg = env1_frame.proj, CostMapConfig()
    frac = tile_valid_fraction(proj.valid, cfg)
    rows, cols = rows_used(proj, cfg, frac), cols_used(proj, cfg, frac)
    assert cols % 64 == 0 and cols < proj.cfg.width_px  # the seen box ends short of the right edge
    rng = np.random.default_rng(3)
    frames = [rng.integers(0, 256, (proj.camera.height, proj.camera.width, 3), np.uint8),
              cv2.resize(env1_frame.bev[:600], (proj.camera.width, proj.camera.height))]
    for frame in frames:
        whole, part = proj.project(frame), proj.project(frame, rows=rows, cols=cols)
        assert part.shape == whole.shape
        assert np.array_equal(part[:rows, :cols], whole[:rows, :cols])
        assert not part[rows:].any() and not part[:, cols:].any()

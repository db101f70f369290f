"""Procedural top-down ground textures (concrete, grass, rocks, pebbles, bush, mud; the trail's dirt, gravel and
mulch) and tree-shadow masks. Feature sizes are in metres, converted with res_m: textures look alike at any resolution.

The trail's terrains: dirt is packed brown earth with embedded grit and faint boot scuffs; gravel loose grey-beige
stones of 2-4 cm with dark gaps; mulch reddish-brown wood chips, elongated and criss-crossed, with deep shade."""

from __future__ import annotations

import math

import cv2
import numpy as np

TERRAIN_NAMES: tuple[str, ...] = ("concrete", "grass", "marble_rocks", "pebble_pavement", "bush", "mud")
TRAIL_TERRAIN_NAMES: tuple[str, ...] = ("dirt", "gravel", "mulch")  # the long trail's own (workbench.sim.trail)

_F32 = np.float32
_CUBIC = 1.0 / 0.856  # cubic upsampling of an iid N(0,1) grid leaves std ~0.856
_U8_STD = 73.9  # std of uniform bytes 0..255


def _grid(rng, shape, gain):
    """Random lattice values with std gain/0.856, pre-compensating the smoothing of cubic upsampling."""
    g = rng.random(shape, dtype=_F32)  # uniform lattices look the same as normal ones and draw 6x faster
    k = gain * _CUBIC * math.sqrt(12.0)
    return cv2.addWeighted(g, k, g, 0.0, -0.5 * k, dst=g)


def _fbm(rng: np.random.Generator, shape, res: float, octaves) -> np.ndarray:
    """Unit-std value noise summing (scale_m, weight) octaves; fresh random grids keep it aperiodic.
    Octaves are summed on the finest octave's small grid and upsampled once (full-res resizes cost most)."""
    h, w = shape
    norm = 1.0 / math.sqrt(sum(wt * wt for _, wt in octaves))
    grid_oct = sorted(((s, wt) for s, wt in octaves if s / res > 1.25), reverse=True)
    pix_w = math.sqrt(sum(wt * wt for s, wt in octaves if s / res <= 1.25)) * norm
    out = None
    if grid_oct:
        cell = grid_oct[-1][0] / res
        th, tw = int(math.ceil(h / cell)) + 1, int(math.ceil(w / cell)) + 1
        acc = _grid(rng, (th, tw), grid_oct[-1][1] * norm)
        for s, wt in grid_oct[:-1]:
            # Coarse octaves are rotated onto the fine grid so value-noise axis artefacts don't align.
            f, a = cell / (s / res), rng.uniform(0, 2 * math.pi)
            n = int(math.ceil(math.hypot(th, tw) * f)) + 4
            g = _grid(rng, (n, n), wt * norm)
            ca, sa = f * math.cos(a), f * math.sin(a)
            m = np.array([[ca, -sa, n / 2 - ca * tw / 2 + sa * th / 2],
                          [sa, ca, n / 2 - sa * tw / 2 - ca * th / 2]])
            acc += cv2.warpAffine(g, m, (tw, th), flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP)
        out = cv2.resize(acc, (w, h), interpolation=cv2.INTER_CUBIC)
    if pix_w > 0:
        # Uniform bytes are ~15x cheaper to draw than normal floats; per-pixel statistics barely matter.
        u = rng.integers(0, 256, shape, dtype=np.uint8)
        k = pix_w / _U8_STD
        if out is None:
            return cv2.addWeighted(u, k, u, 0.0, -127.5 * k, dtype=cv2.CV_32F)
        cv2.addWeighted(out, 1.0, u, k, -127.5 * k, dst=out, dtype=cv2.CV_32F)
    if out is None:  # no octave and no pixel noise: flat
        out = np.zeros(shape, np.float32)
    return out


def _noise(rng, shape, res, scale_m):  # single-octave value noise
    return _fbm(rng, shape, res, [(scale_m, 1.0)])


def _coarse(shape, res, wres):  # shape of the same ground area on a coarser working grid
    return max(2, round(shape[0] * res / wres)), max(2, round(shape[1] * res / wres))


def _smoothstep(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    k = 1.0 / (hi - lo)
    t = cv2.addWeighted(x, k, x, 0.0, -lo * k)
    cv2.min(cv2.max(t, 0.0, dst=t), 1.0, dst=t)
    s = cv2.multiply(t, t)
    return cv2.multiply(s, cv2.addWeighted(t, -2.0, t, 0.0, 3.0, dst=t), dst=s)


def _shade(height_m: np.ndarray, res: float, azimuth: float, gain: float) -> np.ndarray:
    """Linearised Lambert factor 1 + gain * (slope . light): enough for low-relief ground."""
    k = gain / (8.0 * res)  # a 3x3 Sobel is 8x the central difference
    gx = cv2.Sobel(height_m, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(height_m, cv2.CV_32F, 0, 1, ksize=3)
    return cv2.addWeighted(gx, -k * math.cos(azimuth), gy, -k * math.sin(azimuth), 1.0, dst=gx)


def _compose(base, terms, mult=None) -> np.ndarray:
    """RGB = (base + sum field * rgb_coeff) * mult; cv2 in-place ops, 36 MB numpy temporaries are slow."""
    chans, acc = [], np.empty(terms[0][0].shape, _F32)  # one reused accumulator: fresh pages are costly
    for c in range(3):
        f0, k0 = terms[0]
        cv2.addWeighted(f0, float(k0[c]), f0, 0.0, float(base[c]), dst=acc)
        for field, coeff in terms[1:]:
            if coeff[c]:
                cv2.scaleAdd(field, float(coeff[c]), acc, dst=acc)
        if mult is not None:
            cv2.multiply(acc, mult, dst=acc)
        chans.append(cv2.convertScaleAbs(cv2.max(acc, 0.0, dst=acc)))
    return cv2.merge(chans)


def _voronoi(rng, shape, res, spacing_m, jitter, keep=1.0):
    """Jittered-grid Voronoi cells: (distance to own seed in metres, int32 labels)."""
    h, w = shape
    sp = spacing_m / res
    ny, nx = int(h / sp) + 3, int(w / sp) + 3
    yy, xx = np.arange(-1, ny - 1, dtype=_F32)[:, None], np.arange(-1, nx - 1, dtype=_F32)
    jit = rng.random((2, ny, nx), dtype=_F32) * _F32(2 * jitter) + _F32(0.5 - jitter)
    py = ((yy + jit[0]) * _F32(sp)).astype(np.int32).ravel()
    px = ((xx + jit[1]) * _F32(sp)).astype(np.int32).ravel()
    # Dropping seeds merges neighbours into larger cells, widening the size distribution.
    sel = (rng.random(py.size) < keep) & (py >= 0) & (py < h) & (px >= 0) & (px < w)
    img = np.full(shape, 255, np.uint8)
    img[py[sel], px[sel]] = 0
    img[h // 2, w // 2] = img[h // 2, w // 2] if sel.any() else 0  # tiny images still get one cell
    dist, labels = cv2.distanceTransformWithLabels(img, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    return cv2.multiply(dist, float(res), dst=dist), labels


def _cell_edges(labels: np.ndarray) -> np.ndarray:
    """uint8 mask, 0 on 1-px cell borders (a label differs from its upper or left neighbour), 1 inside."""
    e = np.ones(labels.shape, np.uint8)
    np.equal(labels[1:, 1:], labels[:-1, 1:], out=e[1:, 1:])
    e[1:, 1:] &= labels[1:, 1:] == labels[1:, :-1]
    return e


def _concrete(rng, shape, res):
    h, w = shape
    grain = _fbm(rng, shape, res, [(0.004, 1.0), (0.015, 0.5)])
    blotch = _fbm(rng, shape, res, [(2.5, 1.0), (0.8, 0.7), (0.25, 0.4)])
    # Joints and cracks share one darkening mask (255 = darkest).
    lines = np.zeros(shape, np.uint8)
    spacing, ang = rng.uniform(1.4, 1.6) / res, rng.uniform(0.0, math.pi / 2)
    off, thick, diag = rng.uniform(0, spacing, 2), max(1, round(0.008 / res)), math.hypot(h, w)
    for axis in (0, 1):
        a = ang + axis * math.pi / 2
        d, n = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
        for k in range(-int(diag / spacing) - 1, int(diag / spacing) + 2):
            c = np.array([w / 2, h / 2]) + n * (k * spacing + off[axis])
            p0, p1 = ((c - d * diag) * 16).astype(np.int64), ((c + d * diag) * 16).astype(np.int64)
            cv2.line(lines, (int(p0[0]), int(p0[1])), (int(p1[0]), int(p1[1])), 190, thick, cv2.LINE_AA, 4)
    n_cracks, steps = min(250, int(h * w * res * res * 0.12) + 1), 36
    head = rng.uniform(0, 2 * math.pi, (n_cracks, 1)) + np.cumsum(rng.normal(0, 0.3, (n_cracks, steps)), 1)
    seg = rng.uniform(0.3, 1.0, (n_cracks, 1)) * 0.025 / res
    start = rng.uniform(0, 1, (n_cracks, 2)) * (w, h)
    xs = start[:, :1] + np.cumsum(np.cos(head) * seg, 1)
    ys = start[:, 1:] + np.cumsum(np.sin(head) * seg, 1)
    tone, stop = rng.integers(90, 200, n_cracks), rng.integers(steps // 3, steps + 1, n_cracks)
    for i in range(n_cracks):
        pts = (np.stack([xs[i, :stop[i]], ys[i, :stop[i]]], 1) * 16).astype(np.int32)
        cv2.polylines(lines, [pts], False, int(tone[i]), max(1, round(0.003 / res)), cv2.LINE_AA, shift=4)
    pits = cv2.threshold(grain, 2.3, 1.0, cv2.THRESH_BINARY)[1]  # sparse aggregate pores
    mult = cv2.addWeighted(lines, -0.6 / 255.0, pits, -0.2, 1.0, dtype=cv2.CV_32F)
    g0, tint = rng.uniform(170, 182), rng.uniform(-3, 3)
    return _compose((g0 + tint, g0, g0 - tint - 2), [(grain, (7, 7, 7)), (blotch, (6, 6, 5.5))], mult)


def _line_kernel(length_m: float, res: float, angle: float) -> np.ndarray:
    """Antialiased line kernel normalised to unit L2 norm (unit-std noise in, unit-std streaks out)."""
    n = max(3, int(round(length_m / res)) | 1)
    ker, c = np.zeros((n, n), np.uint8), (n - 1) / 2 * 16
    d = (c * math.cos(angle), c * math.sin(angle))
    cv2.line(ker, (int(c - d[0]), int(c - d[1])), (int(c + d[0]), int(c + d[1])), 255, 1, cv2.LINE_AA, 4)
    k = ker.astype(_F32)
    return k / _F32(math.sqrt(float((k * k).sum())))


def _streaks(rng, shape, res, n_layers, length_m, cell_m):
    """Max over layers of noise smeared along random directions: blade or leaf shapes."""
    out = None
    for _ in range(n_layers):
        s = cv2.filter2D(_noise(rng, shape, res, cell_m), cv2.CV_32F,
                         _line_kernel(length_m * rng.uniform(0.7, 1.2), res, rng.uniform(0, math.pi)))
        out = s if out is None else cv2.max(out, s, dst=out)
    return out


def _grass(rng, shape, res):
    layers = []
    for _ in range(4):
        kf = _line_kernel(rng.uniform(0.035, 0.06), res, rng.uniform(0, math.pi))
        # Uniform u8 noise has mean 127.5, std 73.9: folding that into kernel and delta saves two passes.
        s = cv2.filter2D(rng.integers(0, 256, shape, dtype=np.uint8), cv2.CV_32F, kf / _F32(_U8_STD),
                         delta=-127.5 / _U8_STD * float(kf.sum()))
        # Slowly varying bias per orientation: patches where the sward lies one way.
        cv2.scaleAdd(_noise(rng, shape, res, 0.4), 0.4, s, dst=s)
        layers.append(s)
    hue = cv2.subtract(layers[0], layers[1])  # per-blade tint, streaky like the blades
    blades = cv2.max(cv2.max(layers[0], layers[1], dst=layers[1]), cv2.max(layers[2], layers[3]))
    del layers
    patch = _fbm(rng, shape, res, [(1.5, 1.0), (0.5, 0.7), (0.15, 0.4)])
    yellow = cv2.max(_fbm(rng, shape, res, [(2.0, 1.0), (0.6, 0.6)]) - _F32(0.3), 0.0)
    return _compose((48, 76, 26),
                    [(blades, (15, 23, 6)), (hue, (3, 2, 0)), (patch, (7, 11, 3)), (yellow, (26, 13, -2))])


def _marble_rocks(rng, shape, res):
    # Stones are >= 10 cm, so the Voronoi runs on a grid of >= 1.5 cm and is upsampled.
    wres = max(res, 0.015)
    ws = _coarse(shape, res, wres)
    _, lab_c = _voronoi(rng, ws, wres, 0.17, jitter=0.45, keep=0.8)
    edge_c = cv2.distanceTransform(_cell_edges(lab_c), cv2.DIST_L2, 3)
    # Blurring the distance field rounds the stone corners and hides the coarse grid.
    edge_c = cv2.GaussianBlur(edge_c, (0, 0), 0.02 / wres)
    # Ragged outlines: otherwise stones are visibly smooth-edged polygons.
    cv2.scaleAdd(_fbm(rng, ws, wres, [(0.05, 1.0), (0.02, 0.5)]), 0.004 / wres, edge_c, dst=edge_c)
    edge = cv2.resize(edge_c, shape[::-1], interpolation=cv2.INTER_CUBIC)
    cv2.multiply(edge, float(wres), dst=edge)
    nl = int(lab_c.max()) + 1

    def per_stone(lo, hi):
        return cv2.resize(rng.uniform(lo, hi, nl).astype(_F32)[lab_c], shape[::-1],
                          interpolation=cv2.INTER_NEAREST)

    gap = 0.016
    t = cv2.min(cv2.max(cv2.addWeighted(edge, 1 / 0.05, edge, 0.0, -gap / 0.05), 0.0), 1.0)
    stone = cv2.addWeighted(edge, 1 / 0.006, edge, 0.0, 0.5 - gap / 0.006, dst=edge)
    cv2.min(cv2.max(stone, 0.0, dst=stone), 1.0, dst=stone)
    height = cv2.addWeighted(t, 0.04, cv2.multiply(t, t), -0.02, 0.0)  # 2 cm dome, flat crown
    shade = _shade(height, res, rng.uniform(0, 2 * math.pi), 0.7)
    del height  # 36 MB per full-res field: free early to keep peak memory (and page faults) down
    mult = cv2.multiply(shade, cv2.addWeighted(stone, 0.5, t, 0.25, 0.22, dst=stone), dst=shade)
    del t, stone
    # Metre-scale dirt/tone drift so large areas are not uniformly stationary.
    drift = _fbm(rng, shape, res, [(3.0, 1.0), (1.0, 0.6)])
    cv2.multiply(mult, cv2.addWeighted(drift, 0.05, drift, 0.0, 1.0, dst=drift), dst=mult)
    # Veins: wavy contours of a per-stone linear ramp (own direction, 6-14 lines/m) on the coarse grid.
    yc, xc = np.ogrid[0:ws[0], 0:ws[1]]
    ang, freq = rng.uniform(0, math.pi, nl), rng.uniform(6.0, 14.0, nl)
    lut_a, lut_b = (np.cos(ang) * freq * wres).astype(_F32), (np.sin(ang) * freq * wres).astype(_F32)
    ramp = lut_a[lab_c] * xc.astype(_F32) + lut_b[lab_c] * yc.astype(_F32) + rng.random(nl, dtype=_F32)[lab_c]
    cv2.scaleAdd(_fbm(rng, ws, wres, [(0.12, 1.0), (0.04, 0.4)]), 0.35, ramp, dst=ramp)
    vn = cv2.resize(ramp, shape[::-1], interpolation=cv2.INTER_LINEAR)
    vn -= np.floor(vn)
    vein = cv2.absdiff(vn, 0.5, dst=vn)
    cv2.addWeighted(vein, 2.0 / 0.08, vein, 0.0, 1.0 - 1.0 / 0.08, dst=vein)  # ~8% of the period
    cv2.multiply(cv2.max(vein, 0.0, dst=vein), per_stone(-0.5, 1.0), dst=vein)
    # One per-stone tone: brighter stones are also slightly warmer (creamier), darker ones greyer.
    return _compose((214, 209, 198), [(per_stone(-1, 1), (13, 11, 7)), (vein, (-30, -30, -26)),
                                      (_noise(rng, shape, res, 0.004), (3, 3, 3))], mult)


_PEBBLES = np.array([(150, 72, 55), (176, 128, 72), (190, 150, 90), (118, 82, 58), (90, 66, 50), (160, 105, 80),
                     (138, 136, 130), (100, 100, 103), (72, 70, 74), (212, 206, 194), (226, 221, 211),
                     (186, 150, 138)], np.float64)  # reds, ochres, browns, greys, whites


def _pebble_pavement(rng, shape, res):
    d1, labels = _voronoi(rng, shape, res, 0.03, jitter=0.3)
    nl = int(labels.max()) + 1
    # Palette x brightness variants and a radius byte packed in uint32: one gather per pixel for all.
    cols = np.clip(_PEBBLES[:, None, :] * np.linspace(0.85, 1.12, 8)[None, :, None], 0, 255).reshape(-1, 3)
    packed = cols.astype(np.uint32) @ np.array([1, 1 << 8, 1 << 16], np.uint32)
    lut = packed[rng.integers(0, len(packed), nl)] | (rng.integers(0, 256, nl).astype(np.uint32) << 24)
    lut = lut.astype("<u4")  # the byte view below relies on R being the lowest byte
    rgbr = cv2.split(lut[labels].view(np.uint8).reshape(*shape, 4))
    rad = cv2.addWeighted(rgbr[3], 0.007 / 255.0, rgbr[3], 0.0, 0.016, dtype=cv2.CV_32F)  # 1.6-2.3 cm
    rel = cv2.divide(d1, rad, dst=d1)
    # Smooth outline wobble at sub-pebble scale breaks the octagonal look of the L2-mask-5 distance.
    cv2.scaleAdd(_noise(rng, shape, res, 0.012), 0.12, rel, dst=rel)
    soft = max(0.1, res / 0.019)  # ~1 px of antialiasing whatever the resolution
    peb = cv2.addWeighted(rel, -1.0 / soft, rel, 0.0, 1.0 / soft + 0.5)
    cv2.min(cv2.max(peb, 0.0, dst=peb), 1.0, dst=peb)
    # Mortar lines between touching pebbles are ~4 mm: a 1-px border only partly counts at coarse res.
    a = min(1.0, 0.004 / res)
    edges = _cell_edges(labels)
    del labels
    cv2.multiply(peb, cv2.addWeighted(edges, a, edges, 0.0, 1.0 - a, dtype=cv2.CV_32F), dst=peb)
    dome = cv2.max(cv2.subtract(1.0, cv2.multiply(rel, rel, dst=rel), dst=rel), 0.0, dst=rel)
    cv2.multiply(dome, peb, dst=dome)
    shade = _shade(cv2.multiply(dome, rad, dst=rad), res, rng.uniform(0, 2 * math.pi), 0.22)
    cv2.addWeighted(shade, 1.0, dome, 0.4, -0.25, dst=shade)  # bright crown, darker rim
    drift = cv2.addWeighted(_fbm(rng, shape, res, [(3.0, 1.0), (1.0, 0.6)]), 0.06, dome, 0.0, 1.0)
    cv2.multiply(shade, cv2.multiply(peb, drift), dst=shade)
    inv = cv2.subtract(1.0, peb, dst=peb)
    noise8 = rng.integers(0, 256, shape, dtype=np.uint8)
    mortar = cv2.addWeighted(noise8, 0.1, noise8, 0.0, 120.0, dtype=cv2.CV_32F)
    cv2.multiply(mortar, cv2.multiply(inv, drift, dst=drift), dst=mortar)
    del rel, rad, inv, dome
    out = []
    for c in range(3):
        cv2.add(cv2.multiply(rgbr[c], shade, dst=drift, dtype=cv2.CV_32F), mortar, dst=drift)
        out.append(cv2.convertScaleAbs(drift))
    return cv2.merge(out)


def _bush(rng, shape, res):
    clump = _smoothstep(_fbm(rng, shape, res, [(0.45, 1.0), (0.18, 0.55), (0.06, 0.3)]), -0.5, 0.7)
    dome = cv2.sqrt(clump)
    leaf = _smoothstep(_streaks(rng, shape, res, 3, 0.025, 0.01), 0.0, 1.6)  # elongated leaves
    # Strong leaf-scale bumps: lit from one side, each leaf shows a bright and a dark flank.
    height = cv2.addWeighted(dome, 0.15, leaf, 0.012, 0.0)
    shade = cv2.max(_shade(height, res, rng.uniform(0, 2 * math.pi), 0.55), 0.3)
    # Deep gaps between clumps keep some light so lower foliage is faintly visible.
    mult = cv2.multiply(shade, cv2.addWeighted(dome, 0.55, leaf, 0.35, 0.26))
    hue = _fbm(rng, shape, res, [(0.6, 1.0), (0.2, 0.5)])
    return _compose((34, 60, 26), [(leaf, (22, 36, 14)), (hue, (5, 5, -1)),
                                   (_noise(rng, shape, res, 0.02), (5, 5, 3))], mult)


def _mud(rng, shape, res):
    h, w = shape
    low = _fbm(rng, shape, res, [(2.0, 1.0), (0.7, 0.6), (0.25, 0.35)])
    fine = _fbm(rng, shape, res, [(0.04, 1.0), (0.012, 0.6)])
    wet = _smoothstep(_fbm(rng, shape, res, [(1.6, 1.0), (0.5, 0.5), (0.15, 0.25)]), 0.35, 0.6)
    tracks = np.zeros(shape, np.uint8)
    axes = (max(1, int(0.13 / res)), max(1, int(0.05 / res)))
    for _ in range(min(15, int(h * w * res * res / 40.0) + 1)):
        x, y, a = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(0, 2 * math.pi)
        ca, sa = math.cos(a), math.sin(a)
        for i in range(int(rng.integers(4, 20))):  # alternating left/right boot prints
            side, along = 0.09 * (1 if i % 2 else -1) / res, i * 0.35 / res
            cx, cy = x + along * ca - side * sa, y + along * sa + side * ca
            cv2.ellipse(tracks, (int(cx), int(cy)), axes, math.degrees(a), 0, 360, 255, -1)
    trk = cv2.GaussianBlur(tracks, (0, 0), 0.015 / res)
    cv2.max(wet, cv2.multiply(trk, 0.6 / 255.0, dtype=cv2.CV_32F), dst=wet)
    height = cv2.addWeighted(low, 0.02, fine, 0.0015, 0.0)
    cv2.addWeighted(height, 1.0, trk, -0.01 / 255.0, 0.0, dst=height, dtype=cv2.CV_32F)
    lit = _shade(height, res, rng.uniform(0, 2 * math.pi), 1.0)
    # Gloss: sharp highlights where the surface faces the light, plus sparse glints, mostly when wet.
    spec = cv2.add(_smoothstep(lit, 1.1, 1.3), _smoothstep(_noise(rng, shape, res, 0.01), 2.4, 3.0))
    cv2.multiply(spec, cv2.addWeighted(wet, 0.8, wet, 0.0, 0.25), dst=spec)
    mult = cv2.multiply(lit, cv2.addWeighted(wet, -0.34, wet, 0.0, 1.0))  # wet mud: darker, more saturated
    img = _compose((108, 80, 56), [(low, (16, 12, 8)), (fine, (4, 3, 2)), (wet, (-2, -7, -9))], mult)
    s8 = cv2.convertScaleAbs(spec, alpha=150.0)
    return cv2.add(img, cv2.merge([s8, s8, cv2.convertScaleAbs(spec, alpha=140.0)]))


def _dirt(rng, shape, res):
    low = _fbm(rng, shape, res, [(3.0, 1.0), (1.0, 0.7), (0.3, 0.45)])
    fine = _fbm(rng, shape, res, [(0.01, 1.0), (0.004, 0.6)])
    # Embedded grit: sparse small light and dark specks where a fine noise peaks.
    grit = _fbm(rng, shape, res, [(0.012, 1.0)])
    light = _smoothstep(grit, 1.2, 1.8)
    dark = _smoothstep(cv2.multiply(grit, -1.0), 1.4, 2.0)
    height = cv2.addWeighted(low, 0.01, fine, 0.0008, 0.0)
    mult = cv2.max(_shade(height, res, rng.uniform(0, 2 * math.pi), 0.8), 0.5)
    dry = _fbm(rng, shape, res, [(1.5, 1.0), (0.5, 0.5)])  # drier, paler patches
    return _compose((128, 98, 70), [(low, (10, 8, 6)), (fine, (6, 5, 4)), (dry, (8, 8, 7)),
                                    (light, (45, 40, 32)), (dark, (-40, -32, -24))], mult)


_GRAVEL = np.array([(150, 146, 138), (122, 118, 112), (176, 168, 152), (104, 98, 92), (160, 140, 118),
                    (190, 184, 172), (136, 124, 108), (88, 86, 84)], np.float64)  # greys, beiges, a few dark


def _gravel(rng, shape, res):
    d1, labels = _voronoi(rng, shape, res, 0.035, jitter=0.45, keep=0.9)
    nl = int(labels.max()) + 1
    tone = (_GRAVEL[rng.integers(0, len(_GRAVEL), nl)] * rng.uniform(0.85, 1.12, (nl, 1))).astype(_F32)
    rad = rng.uniform(0.017, 0.024, nl).astype(_F32)[labels]
    rel = cv2.divide(d1, rad, dst=d1)
    cv2.scaleAdd(_noise(rng, shape, res, 0.008), 0.15, rel, dst=rel)
    stone = cv2.min(cv2.max(cv2.addWeighted(rel, -4.0, rel, 0.0, 4.6), 0.0), 1.0)
    cv2.multiply(stone, _cell_edges(labels).astype(_F32), dst=stone)
    dome = cv2.max(cv2.subtract(1.0, cv2.multiply(rel, rel)), 0.0)
    shade = _shade(cv2.multiply(dome, rad), res, rng.uniform(0, 2 * math.pi), 0.35)
    # Stones lit, gaps between them deep and dark (loose stones leave holes, not mortar).
    mult = cv2.multiply(shade, cv2.addWeighted(stone, 0.75, dome, 0.15, 0.18))
    drift = _fbm(rng, shape, res, [(2.0, 1.0), (0.6, 0.6)])
    cv2.multiply(mult, cv2.addWeighted(drift, 0.05, drift, 0.0, 1.0), dst=mult)
    chans = []
    for c in range(3):
        ch = cv2.multiply(tone[:, c][labels], mult)
        chans.append(cv2.convertScaleAbs(cv2.add(ch, cv2.multiply(cv2.subtract(1.0, stone), 35.0 - 5 * c))))
    return cv2.merge(chans)


def _mulch(rng, shape, res):
    # Wood chips: noise smeared along several random directions, the brightest layer on top.
    chips = _smoothstep(_streaks(rng, shape, res, 4, 0.05, 0.015), 0.2, 1.8)
    hue = _streaks(rng, shape, res, 2, 0.04, 0.02)  # per-chip tint: redder or greyer wood
    patch = _fbm(rng, shape, res, [(1.2, 1.0), (0.4, 0.6)])
    height = cv2.addWeighted(chips, 0.01, patch, 0.01, 0.0)
    shade = cv2.max(_shade(height, res, rng.uniform(0, 2 * math.pi), 0.6), 0.35)
    mult = cv2.multiply(shade, cv2.addWeighted(chips, 0.6, chips, 0.0, 0.45))
    return _compose((104, 62, 38), [(chips, (36, 22, 12)), (hue, (10, 4, 0)), (patch, (8, 6, 4)),
                                    (_noise(rng, shape, res, 0.006), (4, 3, 2))], mult)


_BUILDERS = {"concrete": _concrete, "grass": _grass, "marble_rocks": _marble_rocks,
             "pebble_pavement": _pebble_pavement, "bush": _bush, "mud": _mud,
             "dirt": _dirt, "gravel": _gravel, "mulch": _mulch}


def _check(shape, res_m):
    """Validated shape plus a working shape: tiny images are built larger and cropped, because cv2
    reads arrays of <= 4 elements as scalars and the coarse grids need a few cells."""
    if len(shape) != 2 or min(shape) <= 0 or not res_m > 0:
        raise ValueError(f"need a positive 2-D shape and res_m > 0, got {shape}, {res_m}")
    h, w, m = int(shape[0]), int(shape[1]), max(64, math.ceil(0.16 / res_m))
    return (h, w), (max(h, m), max(w, m)), float(res_m)


def terrain_texture(name: str, shape: tuple[int, int], res_m: float, rng: np.random.Generator) -> np.ndarray:
    """uint8 RGB image of shape (H, W, 3) of terrain `name` covering H*res_m x W*res_m metres."""
    if name not in _BUILDERS:
        raise ValueError(f"unknown terrain {name!r}; valid names: {', '.join(_BUILDERS)}")
    (h, w), work, res_m = _check(shape, res_m)
    return np.ascontiguousarray(_BUILDERS[name](rng, work, res_m)[:h, :w], dtype=np.uint8)


def shadow_mask(shape: tuple[int, int], res_m: float, rng: np.random.Generator) -> np.ndarray:
    """float32 (H, W) multiplicative light factor: 1.0 in sun, ~0.35-0.5 in tree shadows with soft edges
    (blobby canopy shapes 0.5-3 m with leafy holes)."""
    (h, w), shape, res_m = _check(shape, res_m)
    # Penumbrae have no detail below ~2 cm, so build on a coarser grid and upsample.
    wres = max(res_m, 0.02)
    ws = _coarse(shape, res_m, wres)
    canopy = _fbm(rng, ws, wres, [(3.0, 1.0), (1.2, 0.6), (0.5, 0.35)])
    leafy = _fbm(rng, ws, wres, [(0.12, 1.0), (0.05, 0.6)])
    mask = np.where(cv2.addWeighted(canopy, 2.5, leafy, 0.6, -1.0) > 0, 255, 0).astype(np.uint8)  # cv2.compare's
    mask[leafy > 1.9] = 0  # sun flecks through the canopy
    m = cv2.GaussianBlur(mask.astype(_F32) * _F32(1 / 255.0), (0, 0), 0.05 / wres)
    depth = _F32(0.575) + _F32(0.075) * np.clip(_noise(rng, ws, wres, 2.5), -1.0, 1.0)  # 1 - level
    out = cv2.resize(_F32(1.0) - m * depth, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)
    return np.ascontiguousarray(np.clip(out[:h, :w], 0.35, 1.0), dtype=_F32)

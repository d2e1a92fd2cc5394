"""A row's coupling columns, read off the DEM state and the last exchange (docs/COUPLING.md):
payload, discs in contact outside the payload region, tooth tip, overlaps, the bed's energies;
and the paper model's rope lines drawn in the GIF.

Everything is host-side numpy on arrays the engine returns (``positions()``, ``energies()``);
nothing here steps or changes the simulation.
"""
from __future__ import annotations

import math

import numpy as np

from coupling.core.bed_spec import bed_walls
from coupling.core.bucket import BucketGeometry, payload, points_in_polygon, to_local, to_world

OVERLAP_CHUNK = 1 << 18    # disc pairs per chunk in max_overlap_ratio


def segment_distances(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance [m] of each point (N, 2) to the nearest of the (S, 2, 2) segments: the foot of the
    perpendicular clamped to the segment, u = clip((p - a).e / e.e, 0, 1), d = |a + u e - p|."""
    a, b = segments[:, 0], segments[:, 1]
    e = b - a
    p = points[:, None, :]
    u = np.clip(np.sum((p - a) * e, axis=2) / np.sum(e * e, axis=1), 0.0, 1.0)
    return np.linalg.norm(a + u[..., None] * e - p, axis=2).min(axis=1)


def near_box(points: np.ndarray, segments: np.ndarray, margin_m: float) -> np.ndarray:
    """Indices of the points inside the segments' bounding box grown by ``margin_m``."""
    flat = segments.reshape(-1, 2)
    lo, hi = flat.min(axis=0) - margin_m, flat.max(axis=0) + margin_m
    return np.nonzero(np.all((points >= lo) & (points <= hi), axis=1))[0]


def max_overlap_ratio(x: np.ndarray, r: np.ndarray, segments_world: np.ndarray,
                      clump_of_disc: np.ndarray | None = None) -> float:
    """Largest contact overlap as a fraction of radius: disc-disc (r_i + r_j - d) / min(r_i, r_j)
    and disc-segment (r - d) / r, over all discs and the given (S, 2, 2) segments. 0 if none touch.
    clump_of_disc: per disc its clump (-1: free); members of one clump overlap by design, not by
    contact, and are left out."""
    from scipy.spatial import cKDTree

    worst = 0.0
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    # in chunks: the temporaries of a whole-array evaluation would cost ~100 B per disc at 1M discs
    for k in range(0, len(pairs), OVERLAP_CHUNK):
        i, j = pairs[k:k + OVERLAP_CHUNK, 0], pairs[k:k + OVERLAP_CHUNK, 1]
        ov = r[i] + r[j] - np.hypot(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1])
        if clump_of_disc is not None:
            ci, cj = clump_of_disc[i], clump_of_disc[j]
            ov = np.where((ci >= 0) & (ci == cj), 0.0, ov)
        worst = max(worst, float(np.max(ov / np.minimum(r[i], r[j]))))
    del pairs
    for a, b in segments_world:
        lo, hi = np.minimum(a, b) - r.max(), np.maximum(a, b) + r.max()
        near = np.nonzero(np.all((x >= lo) & (x <= hi), axis=1))[0]
        if not len(near):
            continue
        e = b - a
        u = np.clip(((x[near] - a) @ e) / (e @ e), 0.0, 1.0)
        d = np.hypot(*(a + u[:, None] * e - x[near]).T)
        worst = max(worst, float(np.max((r[near] - d) / r[near])))
    return max(worst, 0.0)


class Observables:
    """The coupling columns of an output row for one run's bucket, discs and bed walls.

    geo: the bucket section (bucket frame); masses_kg, radii_m: the discs' (constant in a run);
    bulk_density_kg_m3: the settled bed's (bank volume = mass / bulk density); walls_m: the bed's
    static segments (S, 2, 2), world frame.  The rope lines drawn in the GIF are the front end's
    (``rope_lines`` of the adapters; the paper model's: :func:`paper_rope_lines`)."""

    def __init__(self, geo: BucketGeometry, masses_kg: np.ndarray, radii_m: np.ndarray,
                 bulk_density_kg_m3: float, walls_m: np.ndarray, clump_of_disc: np.ndarray | None = None):
        self.geo = geo
        self.clump_of_disc = (None if clump_of_disc is None or not np.any(clump_of_disc >= 0)
                              else np.asarray(clump_of_disc))
        self.masses_kg = masses_kg
        self.radii_m = radii_m
        self.bulk_density_kg_m3 = float(bulk_density_kg_m3)
        self.walls_m = np.asarray(walls_m, dtype=float)

    @classmethod
    def for_bed(cls, geo, sim, bed, spec) -> "Observables":
        return cls(geo, sim.masses(), sim.radii(), bed.bulk_density_kg_m3,
                   np.array(bed_walls(spec), dtype=float), sim.clump_of_disc())

    # ---------------------------------------------------------------- frames
    def bucket_segments_world(self, pose) -> np.ndarray:
        """(S, 2, 2) end points of the bucket's segments, world frame."""
        return to_world(self.geo.vertices_m, pose.x_m, pose.y_m, pose.angle_rad)[self.geo.segments]

    def segments_world(self, pose) -> np.ndarray:
        """(S, 2, 2) end points of the bed walls and the bucket's segments, world frame."""
        return np.concatenate([self.walls_m, self.bucket_segments_world(pose)])

    def tip_world(self, pose) -> np.ndarray:
        return to_world(self.geo.tip_m[None], pose.x_m, pose.y_m, pose.angle_rad)[0]

    # ---------------------------------------------------------------- columns
    def row(self, front_row: dict, wrench, positions: np.ndarray, pose, substeps: int,
            energies: dict | None) -> dict:
        """The mechanism's row (``front_row``, under the last wrench) with the coupling columns
        added; ``wrench``: the last exchange's BucketWrench (total and teeth, same point);
        ``energies``: ``Simulation.energies()`` where the bed's ledger is kept, else None."""
        w, teeth = wrench
        m_kg, n_in = payload(positions, self.masses_kg, self.geo, pose.x_m, pose.y_m, pose.angle_rad)
        tip = self.tip_world(pose)
        row = front_row
        row.update(cutting_fx_N=teeth.fx_N, cutting_fy_N=teeth.fy_N, bucket_fx_N=w.fx_N,
                   bucket_fy_N=w.fy_N, bucket_moment_Nm=w.moment_Nm, payload_kg=m_kg,
                   fill_m3=m_kg / self.bulk_density_kg_m3,
                   cutting_resistance_N=math.hypot(teeth.fx_N, teeth.fy_N),
                   cutting_moment_Nm=teeth.moment_Nm, payload_discs=float(n_in),
                   tip_x_m=float(tip[0]), tip_y_m=float(tip[1]), dem_substep=float(substeps),
                   max_overlap_ratio=max_overlap_ratio(positions, self.radii_m, self.segments_world(pose),
                                                       self.clump_of_disc),
                   **self.outside_contacts(positions, pose))
        if energies is not None:
            # the bed's energy ledger (taichi_dem Simulation.energies), J; the bucket is the last body
            e = energies
            row.update(bed_kinetic_J=e["kinetic_J"], bed_potential_J=e["gravity_potential_J"],
                       bed_elastic_J=e["elastic_J"], bed_dissipated_J=e["dissipated_J"],
                       bucket_work_on_bed_J=e["body_work_J"][-1])
        return row

    def outside_contacts(self, positions: np.ndarray, pose) -> dict:
        """Columns ``outside_contact_discs`` and ``outside_contact_kg``: discs touching a bucket segment
        (distance to it < radius) whose centres lie outside the payload region, and their mass: the bed
        under the bucket, or discs lodged on its outside or teeth (carried, not counted as payload)."""
        none = dict(outside_contact_discs=0.0, outside_contact_kg=0.0)
        segs = self.bucket_segments_world(pose)
        near = near_box(positions, segs, float(self.radii_m.max()))
        if not len(near):
            return none
        d = segment_distances(positions[near], segs)
        touch = near[d < self.radii_m[near]]
        if not len(touch):
            return none
        local = to_local(positions[touch], pose.x_m, pose.y_m, pose.angle_rad)
        out = touch[~points_in_polygon(local, self.geo.inner_polygon_m)]
        return dict(outside_contact_discs=float(len(out)), outside_contact_kg=float(self.masses_kg[out].sum()))

    def worst_bucket_overlap(self, positions: np.ndarray, pose) -> tuple[int, float] | None:
        """(disc index, overlap m) of the disc overlapping the bucket most, or None if none does."""
        segs = self.bucket_segments_world(pose)
        near = near_box(positions, segs, float(self.radii_m.max()))
        if not len(near):
            return None
        ov = self.radii_m[near] - segment_distances(positions[near], segs)
        if ov.max() <= 0:
            return None
        return int(near[np.argmax(ov)]), float(ov.max())



def paper_rope_lines(m, pose) -> list[tuple[np.ndarray, np.ndarray]]:
    """Hoist rope (boom point -> hoist hitch H), drag rope (fairlead -> drag hitch D) and the
    rigging link R5 (D -> H) that carries the bucket, world frame, for the paper model ``m``.

    The R5 frame has its origin at D, u along R5 (D -> H); the bucket frame sits at
    ``bucket.origin_local_m`` in it, turned by ``bucket.angle_offset_deg``: with o that
    origin and th5 = angle - offset, D = pose - Rot(th5) o and H = D + Rot(th5) (r5, 0)."""
    th5 = pose.angle_rad - m.bucket_angle_offset_rad
    o = np.asarray(m.cfg.bucket.origin_local_m, dtype=float)
    d, h = to_world(np.array([-o, (m.r5_m, 0.0) - o]), pose.x_m, pose.y_m, th5)
    return [(np.asarray(m.boom_point_m, float), h), (np.asarray(m.fairlead_m, float), d), (d, h)]

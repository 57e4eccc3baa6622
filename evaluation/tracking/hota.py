"""HOTA (Luiten et al., IJCV 2020): detection and association accuracy averaged over IoU thresholds.

For each threshold alpha, detections are matched one-to-one per frame (maximising IoU weighted by how
well each ground-truth id and predicted id agree over the whole sequence); matched pairs with IoU >= alpha
are true positives. DetA = TP / (TP + FN + FP); AssA is, over the true positives, the mean of
TPA / (TPA + FNA + FPA) for the pair's two ids; HOTA_alpha = sqrt(DetA * AssA); HOTA, DetA and AssA are
means over alpha. LocA is the mean IoU of the true positives over the thresholds that have any.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.optimize import linear_sum_assignment

from services.tracking.boxes import iou_matrix

logger = logging.getLogger(__name__)

ALPHAS = np.round(np.arange(0.05, 0.951, 0.05), 2)
_EPS = 1e-9


def hota(gt: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    """HOTA, DetA, AssA and LocA of predicted rows against ground-truth rows (frame, id, x, y, w, h)."""
    gt = np.asarray(gt, dtype=np.float64).reshape(-1, 6)
    pred = np.asarray(pred, dtype=np.float64).reshape(-1, 6)
    gt_ids, gt_index = np.unique(gt[:, 1], return_inverse=True)
    pred_ids, pred_index = np.unique(pred[:, 1], return_inverse=True)
    gt_count = np.bincount(gt_index, minlength=len(gt_ids)).astype(np.float64)
    pred_count = np.bincount(pred_index, minlength=len(pred_ids)).astype(np.float64)

    frames = []
    potential = np.zeros((len(gt_ids), len(pred_ids)))
    for frame in np.union1d(gt[:, 0], pred[:, 0]):
        g_rows, p_rows = np.flatnonzero(gt[:, 0] == frame), np.flatnonzero(pred[:, 0] == frame)
        g, p = gt_index[g_rows], pred_index[p_rows]
        sim = iou_matrix(gt[g_rows, 2:6], pred[p_rows, 2:6])
        frames.append((g, p, sim))
        if sim.size:
            share = sim.sum(1, keepdims=True) + sim.sum(0, keepdims=True) - sim
            potential[np.ix_(g, p)] += np.divide(sim, share, out=np.zeros_like(sim), where=share > _EPS)
    alignment = potential / np.maximum(gt_count[:, None] + pred_count[None, :] - potential, _EPS)

    tp = np.zeros(len(ALPHAS))
    loc = np.zeros(len(ALPHAS))
    matches = np.zeros((len(ALPHAS), len(gt_ids), len(pred_ids)))
    for g, p, sim in frames:
        if not sim.size:
            continue
        score = alignment[np.ix_(g, p)] * sim
        rows, cols = linear_sum_assignment(-score)
        matched_sim = sim[rows, cols]
        positive = score[rows, cols] > _EPS
        for a, alpha in enumerate(ALPHAS):
            keep = positive & (matched_sim >= alpha - _EPS)
            tp[a] += keep.sum()
            loc[a] += matched_sim[keep].sum()
            np.add.at(matches[a], (g[rows[keep]], p[cols[keep]]), 1.0)

    fn = len(gt) - tp
    fp = len(pred) - tp
    det_a = tp / np.maximum(tp + fn + fp, _EPS)
    union = gt_count[None, :, None] + pred_count[None, None, :] - matches
    ass_per_pair = np.divide(matches, union, out=np.zeros_like(matches), where=union > _EPS)
    ass_a = (matches * ass_per_pair).sum(axis=(1, 2)) / np.maximum(tp, _EPS)
    found = tp > 0
    loc_a = float((loc[found] / tp[found]).mean()) if found.any() else 0.0
    hota_alpha = np.sqrt(det_a * ass_a)
    return {
        "hota": float(hota_alpha.mean()),
        "deta": float(det_a.mean()),
        "assa": float(ass_a.mean()),
        "loca": loc_a,
    }

"""The fingers' evidence over time: how much one image says about a finger's angles, and
a filter across images (the same, causal, offline and live; offline also smooths back).

Vision's hand points are noisy where a hand is small in the image: about a tenth of the
palm's size per axis, levelling off at a few pixels for small hands (docs/accuracy-lab.md
gives the published figures the lab's observation model rests on). One image's fit of a
finger's three joints to its four points is then tens of degrees off on a hand 50 px
across. So each finger (of each hand) keeps a state, per angle of its chain (fingers:
MCP, an unused one, PIP, DIP; the thumb: CMC flexion and abduction, MP, IP): a mean and a
variance, radians. Between images the variance grows (a random walk: ``RATE_VAR``, the
fastest the hand moves between poses); an image's fit is a MAP estimate, the state's
prediction its prior with the weight the two variances give (``prior_weights``); the
fit's own variance is the points' noise over the angle's lever arms
(``measurement_var``); the state takes the product of the two (``FingerTrack.update``).
A fit that moves an angle far beyond both variances is an outlier and only widens the
state (``GATE_SD``). Offline, ``FingerTrack.smoothed`` runs Rauch-Tung-Striebel back over
the updates: no lag at a step change, at the cost of looking ahead (live cannot).

Units: angles radians, variances radians squared, times seconds (the take's clock),
point noise in hand sizes (the hand's length in the image, as the fit's residuals).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .evidence import FADE_S, HOLD_S

# Vision's point noise the solver assumes, per axis: this fraction of the palm's size in
# the image (wrist to middle knuckle) in quadrature with a floor (pixels): the figures
# docs/accuracy-lab.md justifies (a tenth of the palm, 40 px for small hands).
POINT_SD_OF_PALM = 0.10
POINT_SD_FLOOR_PX = 40.0
# How fast a finger's angles may change between images: a random walk of this variance a
# second (radians squared): 1 rad^2/s is an sd of 15 degrees over one image at 15 Hz, 31
# over the 0.3 s the quickest change of grip takes. Measured on the lab (bench/
# extremities.py's clips, 8 s): 3 and 8 follow the noise more (camera frames 23.5 and
# 26.2 deg against 22.0); a step change is followed within a few images (the tests').
RATE_VAR = 1.0
# A fit this many combined sds off the prediction is an outlier (a wrong branch, a
# crossed finger): it widens the state instead of moving it.
GATE_SD = 3.0
# The fit's angles see the points through the projection: this factor on the in-plane
# variance stands for the foreshortened ones (a finger curling toward the camera).
DEPTH_FACTOR = 2.0
# The fit's robust loss (Cauchy's scale) and its rejection (RMS residual), in sds of the
# points' noise on the hand's size (when above the fixed floors of HandOptions).
CAUCHY_PER_SD = 3.0
REJECT_PER_SD = 3.0
# What the noise model counts against an image's own residuals (noise_sd): degrees of
# freedom of a pooled variance (an image of five fingers and a palm has some 20).
PRIOR_DOF = 0.5
# The state is forgotten after this long without an update (its variance would be
# beyond any image's): the next fit starts afresh. The default of FingerTrack.forget_s;
# the hand solver passes its HandOptions.prior_s (the same by default).
FORGET_S = HOLD_S + FADE_S


def point_sd(palm_px: float | np.ndarray, size_px: float | np.ndarray) -> np.ndarray:
    """The points' noise sd per axis in hand sizes, for a palm ``palm_px`` pixels long
    (wrist to middle knuckle) on a hand ``size_px`` long in the image."""
    palm = np.asarray(palm_px, float)
    return POINT_SD_OF_PALM * np.sqrt(palm**2 + POINT_SD_FLOOR_PX**2) / np.asarray(size_px, float)


def noise_sd(model_sd: float, sum_sq: float, dof: int) -> float:
    """The points' noise sd (hand sizes, per axis) in one image: the model's
    (``point_sd``) pooled with what the image's fits left over - ``sum_sq`` (hand sizes
    squared, both axes) over ``dof`` degrees of freedom (coordinates less parameters) -
    the model counting as PRIOR_DOF of them. Exact points leave nothing and are
    trusted (the priors and couplings then hardly move them); noisy ones leave about
    the model's."""
    if not (np.isfinite(sum_sq) and dof > 0):
        return float(model_sd)
    return float(np.sqrt((PRIOR_DOF * model_sd**2 + sum_sq) / (PRIOR_DOF + dof)))


def measurement_var(levers: np.ndarray, length: float, sd: float, confidence: np.ndarray) -> np.ndarray:
    """(n, 4) one image's variance (radians squared) of each angle of n chains.

    Args:
        levers: (n, 4, 3) metres: how far each of the chain's three moving points is
            from the joint the angle turns (0 where the angle does not move it).
        length: metres, the hand's length (the residuals' unit).
        sd: the points' noise in hand sizes (``point_sd``).
        confidence: (n, 3) the moving points' confidences (0..1): weights, as in the fit.
    """
    info = (confidence[:, None, :] * (levers / length) ** 2).sum(axis=-1)  # per hand size squared
    with np.errstate(divide="ignore"):
        return np.where(info > 0, DEPTH_FACTOR * sd**2 / np.maximum(info, 1e-300), np.inf)


def prior_weights(prior_var: np.ndarray, sd: float) -> np.ndarray:
    """The fit's prior weights (per radian squared, against the residuals squared in hand
    sizes) for a prediction of variance ``prior_var`` (radians squared, any shape) when
    the points' noise is ``sd`` hand sizes: the MAP's ratio sd^2 / var, 0 for no prior."""
    with np.errstate(divide="ignore"):
        return np.where(np.isfinite(prior_var), sd**2 / np.maximum(prior_var, 1e-12), 0.0)


# How a finger's joints curl together (a pseudo-observation after each update, angles
# in the chain's order): (a, b, k, sd) says angle b is k times angle a within sd
# radians. A finger's DIP follows its PIP at two thirds (the tendons couple them: Rijpkema
# & Girard 1991; the lab's truth makes the same assumption), its PIP its MCP loosely
# (grasps flex them together; Santello et al. 1998); the thumb's IP its MP loosely.
FINGER_COUPLING = ((2, 3, 2.0 / 3.0, np.radians(10.0)), (0, 2, 1.0, np.radians(35.0)))
THUMB_COUPLING = ((2, 3, 1.0, np.radians(35.0)),)


def couple(mean: np.ndarray, var: np.ndarray, coupling) -> tuple[np.ndarray, np.ndarray]:
    """``mean`` (4,), ``var`` (4,) after each of ``coupling``'s pseudo-observations (b -
    k a = 0 within sd), a Kalman update of the two angles (their variances shrink as a
    diagonal state's would)."""
    mean, var = mean.copy(), var.copy()
    for a, b, k, sd in coupling:
        if not (np.isfinite(var[a]) and np.isfinite(var[b])):
            continue
        s = k * k * var[a] + var[b] + sd * sd
        miss = mean[b] - k * mean[a]
        mean[a] += k * var[a] / s * miss
        mean[b] -= var[b] / s * miss
        var[a] -= (k * var[a]) ** 2 / s
        var[b] -= var[b] ** 2 / s
    return mean, var


@dataclass
class FingerTrack:
    """One finger's state across images: its last update and, for the offline smoother,
    every update (time, prediction, posterior). Angles (4,) radians; variances (4,);
    ``coupling``: FINGER_COUPLING or THUMB_COUPLING; ``forget_s``: seconds, see FORGET_S."""

    coupling: tuple = FINGER_COUPLING
    forget_s: float = FORGET_S
    t: float = np.nan
    mean: np.ndarray = field(default_factory=lambda: np.zeros(4))
    var: np.ndarray = field(default_factory=lambda: np.full(4, np.inf))
    history: list = field(default_factory=list)  # (key, t, prior mean, prior var, mean, var)

    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The state's mean (4,) and variance (4,) at ``t`` seconds (infinite when it has
        none, or it is older than ``forget_s``, or ``t`` is before its last update)."""
        dt = t - self.t
        if not (0.0 <= dt <= self.forget_s):
            return self.mean.copy(), np.full(4, np.inf)
        return self.mean.copy(), self.var + RATE_VAR * dt

    def update(self, t: float, fit: np.ndarray, fit_var: np.ndarray, key=None) -> np.ndarray:
        """Take one image's fit (4,) radians, of variance ``fit_var`` (4,) - a MAP
        estimate with this track's prediction as its prior, so the posterior is the fit
        with the two variances' product-combined variance. An angle the fit moved beyond
        GATE_SD combined sds of the prediction keeps the prediction (its variance grows
        to the two's sum). Returns the new mean; ``key`` tags the update for
        ``smoothed`` (offline; None: not kept)."""
        prior, pvar = self.predict(t)
        post = np.asarray(fit, float).copy()
        with np.errstate(invalid="ignore", divide="ignore"):
            var = 1.0 / (1.0 / pvar + 1.0 / fit_var)  # (an infinite one: the other)
            outlier = np.isfinite(pvar) & (np.abs(post - prior) > GATE_SD * np.sqrt(pvar + fit_var))
        post[outlier] = prior[outlier]
        var[outlier] = (pvar + fit_var)[outlier]
        post, var = couple(post, var, self.coupling)
        if key is not None:  # (live keeps no history: it never smooths back)
            self.history.append((key, t, prior, pvar, post.copy(), var.copy()))
        self.t, self.mean, self.var = float(t), post, var
        return post

    def smoothed(self) -> dict:
        """Rauch-Tung-Striebel over the history (random walk: the prediction of each
        update is the last posterior): key -> (4,) the smoothed angles, radians."""
        out = {}
        nxt = None  # the later update's (prior mean, prior var, smoothed mean)
        for key, _t, prior, pvar, mean, var in reversed(self.history):
            s = mean
            if nxt is not None:
                n_prior, n_pvar, n_s = nxt
                with np.errstate(invalid="ignore"):
                    gain = np.where(np.isfinite(n_pvar), var / np.where(np.isfinite(n_pvar), n_pvar, 1.0), 0.0)
                s = mean + gain * (n_s - n_prior)
            out[key] = s
            nxt = (prior, pvar, s)
        return out

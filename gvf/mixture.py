r"""Online combinations of predictions: exponentially weighted averages (Hedge) over the members of a GVF layer.

N members predict the same n GVFs (e.g. N advisers trained in N simulated scenes, or a from-scratch learner beside an
adviser-based one).  The combination predicts, at every step t, for GVF j of pool p,

    yhat_{t,j} = sum_i w_{t,i,p} y_{t,i,j},     w_{t,i,p} = pi_i exp(-eta_t L_{t,i,p}) / sum_k pi_k exp(-eta_t L_{t,k,p})

(the exponentially weighted average forecaster, Vovk 1990; Littlestone & Warmuth 1994; Freund & Schapire 1997's Hedge;
Cesa-Bianchi & Lugosi 2006, *Prediction, Learning, and Games*, Sec. 2.1 and 3.3), with prior weights pi and
L_{t,i,p} the cumulative loss of member i over the GVFs of pool p, from the targets that have completed by t.

**The target** of step s for GVF j is the h_j-step return bootstrapped on the combination's own prediction,

    G_{s,j} = sum_{k=0}^{h_j-1} gamma_j^k b_j c_{s+k+1,j} + gamma_j^{h_j} yhat_{s+h_j,j}       (b = 1 or 1 - gamma),

known at step s + h_j.  It is the same target for every member (the experts setting), it needs no ideal prediction,
and it is the complete return when h_j reaches the horizon (gamma^h -> 0): then the loss is exactly what the NRMSE
learning curves measure.  ``horizon="timescale"`` (the default) takes h_j = 1 / (1 - gamma_j), the GVF's own
timescale (gamma^h ~ 1/e): a signal after 8 or 32 steps instead of the ~150 of the complete return
(``horizon="return"``: gamma^h <= 0.01).

**The loss** of member i on GVF j at step s is (y_{s,i,j} - G_{s,j})^2 / v_j, with v_j the squared width of the range
GVF j's prediction can take (``scale``; the topology gives the target's range, times 1 / (1 - gamma) for a cumulative
GVF), so one eta fits signals of any size and eta = 1/2 is the exp-concavity bound below (B = the range); a pool
sums its GVFs' losses (``pool``:
``"all"``, one weight per member for the whole layer -- the evidence that an adviser's scene is right is shared by all
its GVFs --, ``"group"``, per question, or ``"gvf"``).  ``half_life`` (steps), if set, discounts old losses
(L <- 2^{-1/half_life} L + loss), so the combination can follow a member that becomes better later (a learner).

**What it guarantees.**  For a squared loss and predictions and targets within B of each other, the exponentially
weighted average is eta-exp-concave for eta <= 1 / (2 B^2) -- eta <= 1/2 on the range-normalised losses here -- and
then, for EVERY sequence of targets revealed one step late (the usual online protocol, ``horizon=1``), its
cumulative loss is at most that of any member i plus ln(1 / pi_i) / eta (Cesa-Bianchi & Lugosi 2006, Prop. 3.1 with
Thm. 3.2 on exp-concave losses; Kivinen & Warmuth 1999; ``tests/test_mixture.py`` checks it on adversarial members).
Targets known h steps late cost a factor h + 1 for the variant that runs h + 1 forecasters on interleaved steps
(Weinberger & Ordentlich 2002); this class is the single delayed forecaster, for which we claim no more than that
reduction's flavour.  So a combination holding the from-scratch learner as a member with prior pi_0 is, in that
regime, never worse than it by more than a constant, ln(1 / pi_0) / eta, over the whole stream, whatever the other
members do.  The bank's own combination (``adviser.bank.combine``) uses a larger constant eta, 10, to find the scene
within seconds on 46-s logs: there the bound says little; it is not meant to be safe.  ``adviser=safe`` combines at
the adaptive rate below.

**An adaptive learning rate** (``eta="adaptive"``: AdaHedge, de Rooij, van Erven, Grunwald & Koolen 2014, "Follow the
Leader If You Can, Hedge If You Must", JMLR 15, Sec. 2) needs no eta; it is fast when it can be and slows down when
it must.  Per pool, with the weights w_t of the round in which a loss vector l_t (N,) arrives,

    h_t = w_t . l_t                                      (the Hedge loss)
    m_t = -(1 / eta_t) ln sum_i w_{t,i} exp(-eta_t l_{t,i})   (the mix loss; if eta_t = inf: min_i l_{t,i} over w_t > 0)
    Delta_t = Delta_{t-1} + (h_t - m_t),       eta_{t+1} = D / Delta_t   (eta = inf, follow the leader, while Delta = 0)

with D = ln N.  Delta, the cumulative mixability gap, grows only when the weights are spread over members that
disagree: while one member is consistently better, eta stays large and the combination follows it within a few
targets; when the lead changes hands (a member better in one stretch and worse in the next, as an adviser is on a
scene it half covers), eta falls and the combination stops chasing the last leader.  What it guarantees, on losses
in [0, 1] revealed one step late: the mix loss with non-increasing eta obeys M_T <= L_{T,i} + ln(1 / pi_i) / eta_T
(their Lemma 1, with the prior pi in place of the uniform weights), and H_T = M_T + Delta_T, so for EVERY member i

    H_T - L_{T,i} <= (ln(1 / pi_i) / D) Delta_{T-1} + Delta_T,

and, for the uniform prior, H_T - min_i L_{T,i} <= 2 sqrt(L* (T - L*) / T ln N) + (16/3) ln N + 2 (their Thm. 8);
each prediction's squared loss is at most the Hedge loss of the weights it was made with (Jensen).  With prior
pi_0 = 0.99 on learning from scratch and N = 2, the regret to scratch is at most 1.015 Delta_T, and Delta_T is
O(sqrt(T ln N)) in the worst case (the proof of their Thm. 8 bounds it) and stays small while one member leads
(``tests/test_mixture.py`` checks both bounds and the recursion, against a plain loop from the paper).
These hold for the game in which the targets are taken in the order they complete; the combination plays each of
that game's weight vectors one step later (step t predicts before taking in the targets that complete at t) and h_j
steps after the prediction they score, so for delayed targets they are the guarantee's flavour, not a theorem (the
same reduction as above).  ``tests/test_mixture.py`` also plays an adversary that punishes whichever member the
combination weighs more: a constant eta = 30 pays 1/4 per step there, AdaHedge stays below 3 sqrt(T).  Measured
against that constant eta = 30, which it replaced in ``adviser=safe``: README, "A bank of advisers and a safe arm".

**Off-policy GVFs** (a question about a target policy pi other than the behaviour mu; ``step(..., rho_t)``): the
target above is what the behaviour's trajectory gave, not what pi's would have.  The target is then the
per-decision importance-sampled return (Precup, Sutton & Singh 2000, "Eligibility Traces for Off-Policy Policy
Evaluation", Sec. 3, per-decision importance sampling),

    G_{s,j} = sum_{k=0}^{h_j-1} gamma_j^k W_{s,k+1,j} b_j c_{s+k+1,j} + gamma_j^{h_j} W_{s,h_j,j} yhat_{s+h_j,j},
    W_{s,k,j} = prod_{i=1}^{k} rho_{s+i,j},

with rho_t = pi(A_{t-1} | S_{t-1}) / mu(A_{t-1} | S_{t-1}), the ratio of the action that made the transition
t-1 -> t (as the learners take it, ``gvf.learners.gtd``): each cumulant is weighted by the ratios of the actions
before it only.  E_mu[G | S_s] = E_pi[G | S_s] (their Thm. 1), so E_mu[(y - G)^2 | S_s] = (y - E_pi[G | S_s])^2 +
Var_mu(G | S_s), and the variance term is the same for every member (they share the target): the expected difference
of two members' losses is the difference of their squared errors against pi's expected target.  A bump met while
driving forward, after which the behaviour backs off (rho = 0), still counts in full; only what follows the back-off
is cut.  (Weighting each loss by the whole window's ratio instead, W_{s,h} (y - G)^2, is unbiased too, but every
window in which the behaviour left pi after the event gets weight 0: on a robot that backs off every bump, almost
every window that holds a bump.)  ``rho_t=None`` is rho = 1: the on-policy combination, unchanged.

**Coverage, and control variates** (``control_variate``).  Thm. 1 needs mu(a | s) > 0 wherever pi(a | s) > 0.  A
reflex that backs off deterministically breaks it where it matters: at a firing, mu(forward) = 0, so every target
whose window holds the firing is cut to the cumulants before it (rho = 0 after it), whatever driving on would have
met -- at exactly the states the reflex judged dangerous the target says "no bump", and the members that predict
bumps lose to those that do not.  The per-decision return with control variates (Sutton & Barto 2018, *Reinforcement
Learning: An Introduction*, 2nd ed., Eq. 7.13; Precup, Sutton & Singh 2000) replaces a cut tail by an estimate V
instead of 0:

    G_{s:s+h} = rho_{s+1} (b c_{s+1} + gamma G_{s+1:s+h}) + (1 - rho_{s+1}) V_s,     G_{s+h:s+h} = V_{s+h},

    i.e.  G_s = sum_{k=0}^{h-1} gamma^k [W_{s,k+1} b c_{s+k+1} + (W_{s,k} - W_{s,k+1}) V_{s+k}] + gamma^h W_{s,h} V_{s+h}

(W_{s,0} = 1).  Where coverage holds it has the same expectation (E_mu[rho_{s+1} | S_s] = 1, so each control-variate
term has mean 0) and a lower variance; where it fails, the tail is V's.  ``control_variate="member"``: V is each
member's own prediction, so each member is scored against its own h-step off-policy return -- the target it would
itself learn from -- and at a state where the behaviour left pi for certain, no member is charged for what was not
observed (its error there is multiplied by rho_{s+1} = 0); what it cannot tell apart is a member that predicts no bump
on trajectories the reflex diverted from one that predicts the bump the reflex prevented: only the bumps that do
happen, and the behaviour's own random choices, separate them.  ``control_variate="combination"``: V is the
combination's yhat, one target for all members (the experts setting, as the bootstrap above); at a certain departure
from pi the members are then scored against what the combination predicted there.  ``None`` (the default): no control
variate, the targets above, unchanged.

**Members that join late** (``step(..., awake_t)``: the specialists of Freund, Schapire, Singer & Warmuth 1997,
"Using and combining predictors that specialize", STOC; Cesa-Bianchi & Lugosi 2006, Sec. 4.8).  A member may be
asleep -- an adviser of a bank that is still being trained while the stream plays.  At step t the combination is
over the awake members only, their weights renormalised,

    yhat_t = sum_{i in A_t} w_{t,i} y_{t,i} / sum_{i in A_t} w_{t,i},

and a member's loss on the target of step s counts only if it was awake at s (its prediction then is what is
scored).  A member asleep at s is charged instead the Hedge loss of the members awake at s, h_s = sum_{i in A_s}
w~_i l_{s,i} (w~: the current weights renormalised over A_s): the specialists reduction, under which the weights of
the awake members relative to each other are exactly those of the Hedge over them alone, and a member that wakes
enters with the combination's record instead of a clean slate (ahead of members that did worse than the combination
while it slept, behind those that did better).  The regret to a member i then holds over the rounds it was awake
(Freund et al. 1997, Thm. 1, for a constant eta; for AdaHedge the sleepers' losses enter its mixability gap as the
reduction says, and we claim no more than that bound's flavour).  ``tests/test_mixture.py`` checks the recursion
against a plain loop and the property that a member asleep throughout changes nothing for the others.  With every
member awake (the default) nothing changes.

Cost per step: O(N n) for the prediction and O(H n + N n) for the targets (H the largest horizon); the adaptive rate
adds O(N n_pools) (one log-sum-exp per pool that received a target).
"""
from __future__ import annotations

import numpy as np

__all__ = ["Hedge", "POOLS", "CONTROL_VARIATES"]

POOLS = ("all", "group", "gvf")
CONTROL_VARIATES = (None, "member", "combination")


class Hedge:
    """Exponentially weighted average of ``n_members`` members' predictions of ``len(gamma)`` GVFs.

    Args:
      gamma: (n,) continuation of each GVF; ``form``: "cumulative" (b = 1) or "instantaneous" (b = 1 - gamma).
      pools: (n,) integer pool of each GVF (weights are per member and pool).
      eta: the learning rate on the scale-free losses, or "adaptive" (AdaHedge: eta_t = ln N / Delta_{t-1} per pool).
      prior: (n_members,) prior weights pi (default uniform), > 0.
      horizon: "timescale" (h_j = round(1 / (1 - gamma_j))), "return" (the complete return: the least h_j with
        gamma_j^h_j <= 0.01, no bootstrap worth speaking of), or an int number of steps for every GVF.
      half_life: None, or the number of steps over which past losses lose half their weight.
      scale: (n,) the squared width of each GVF's range of values, v_j (default 1).
      control_variate: None, "member" or "combination": off-policy targets with control variates, V = each member's
        own prediction or the combination's (module docstring, "Coverage, and control variates").

    Use: ``y_t = hedge.step(Y_t, c_t)`` at every step t = 0, 1, ... with the members' predictions ``Y_t`` (N, n) made
    at t and the cumulants ``c_t`` (n,) of the transition t-1 -> t (ignored at t = 0); it returns yhat_t (n,).  For
    off-policy GVFs, ``hedge.step(Y_t, c_t, rho_t)`` with the importance-sampling ratios ``rho_t`` (n,) of that
    transition (1 for an on-policy GVF): the targets are per-decision importance sampled (module docstring).
    ``awake_t`` (N,) bool: which members take part at step t (default all; module docstring, "Members that join
    late"); an asleep member's row of ``Y_t`` is not read.
    """

    def __init__(self, n_members: int, gamma, form: str = "cumulative", pools=None, eta: float = 1.0, prior=None,
                 horizon="timescale", half_life: float | None = None, scale=None, control_variate: str | None = None):
        self.gamma = np.atleast_1d(np.asarray(gamma, dtype=np.float64))
        n = self.gamma.size
        if n_members < 1:
            raise ValueError(f"Hedge: needs at least one member, got {n_members}")
        if np.any((self.gamma < 0) | (self.gamma >= 1)):
            raise ValueError(f"Hedge: every gamma must lie in [0, 1), got {self.gamma}")
        if form not in ("cumulative", "instantaneous"):
            raise ValueError(f"Hedge: form must be 'cumulative' or 'instantaneous', got '{form}'")
        self.adaptive = isinstance(eta, str)
        if self.adaptive and eta != "adaptive":
            raise ValueError(f"Hedge: eta must be a number > 0 or 'adaptive', got '{eta}'")
        if not self.adaptive and not (isinstance(eta, (int, float, np.floating, np.integer)) and eta > 0
                                      and np.isfinite(eta)):
            raise ValueError(f"Hedge: eta must be > 0 or 'adaptive', got {eta!r}")
        self.N, self.n = int(n_members), n
        self.eta = None if self.adaptive else float(eta)
        self.b = np.ones(n) if form == "cumulative" else 1.0 - self.gamma
        self.pools = np.zeros(n, dtype=np.intp) if pools is None else np.asarray(pools, dtype=np.intp)
        if self.pools.shape != (n,) or self.pools.min() < 0:
            raise ValueError(f"Hedge: pools must give a non-negative pool per GVF, shape ({n},), got {self.pools}")
        self.n_pools = int(self.pools.max()) + 1
        prior = np.full(self.N, 1.0 / self.N) if prior is None else np.asarray(prior, dtype=np.float64)
        if prior.shape != (self.N,) or np.any(prior <= 0) or not np.all(np.isfinite(prior)):
            raise ValueError(f"Hedge: prior must be {self.N} positive weights, got {prior}")
        self.log_prior = np.log(prior / prior.sum())
        if horizon == "timescale":
            self.h = np.maximum(1, np.rint(1.0 / (1.0 - self.gamma)).astype(np.intp))
        elif horizon == "return":
            with np.errstate(divide="ignore"):
                self.h = np.maximum(1, np.ceil(np.log(0.01) / np.log(np.maximum(self.gamma, 1e-300)))).astype(np.intp)
        else:
            if not isinstance(horizon, (int, np.integer)) or int(horizon) < 1:
                raise ValueError(f"Hedge: horizon must be 'timescale', 'return' or an int >= 1, got {horizon!r}")
            self.h = np.full(n, int(horizon), dtype=np.intp)
        self.decay = 1.0 if half_life is None else 0.5 ** (1.0 / float(half_life))
        self.scale = np.ones(n) if scale is None else np.broadcast_to(np.asarray(scale, dtype=np.float64), (n,)).copy()
        if np.any(~(self.scale > 0)) or not np.all(np.isfinite(self.scale)):
            raise ValueError(f"Hedge: scale must be positive and finite, got {self.scale}")
        if control_variate not in CONTROL_VARIATES:
            raise ValueError(f"Hedge: control_variate must be one of {CONTROL_VARIATES}, got {control_variate!r}")
        self.control_variate = control_variate
        H = int(self.h.max())
        self.H = H
        # ring buffers over the last H steps: the members' predictions and the partial returns of those steps
        self._Y = np.zeros((H, self.N, n))
        self._P = np.zeros((H, n))
        self._W = np.ones((H, n))  # off-policy: W_{s,k}, the product of the ratios since step s (exactly 1 on-policy)
        self._A = np.ones((H, self.N), dtype=bool)  # the members awake at each step of the window
        self._last_asleep = -1  # the last step at which a member was asleep (-1: none yet; then nothing is masked)
        if control_variate is not None:  # the estimates V_s of each step, and each member's control-variate sums
            self._V = np.zeros((H, self.N, n))
            self._Q = np.zeros((H, self.N, n))
        self._gpow = self.gamma[None, :] ** np.arange(H)[:, None]  # gamma^age, (H, n)
        self._gamma_h = self.gamma ** self.h
        self.L = np.zeros((self.N, self.n_pools))  # cumulative (discounted) loss per member and pool
        self.D = float(np.log(self.N)) if self.N > 1 else 1.0  # AdaHedge's complexity constant, ln N
        self.Delta = np.zeros(self.n_pools)  # AdaHedge: cumulative mixability gap per pool
        self.n_targets = np.zeros(n)
        self.t = -1
        self.weights = np.exp(self.log_prior)[:, None].repeat(self.n_pools, 1)  # (N, n_pools), current

    # ------------------------------------------------------------------------------------------------------------
    def eta_t(self) -> np.ndarray:
        """(n_pools,) the learning rate of each pool now: eta, or AdaHedge's D / Delta (inf while Delta = 0)."""
        if not self.adaptive:
            return np.full(self.n_pools, self.eta)
        return np.divide(self.D, self.Delta, out=np.full(self.n_pools, np.inf), where=self.Delta > 0)

    def _rate(self):
        """eta (a number) for a constant rate, else AdaHedge's per-pool ``eta_t()``."""
        return self.eta_t() if self.adaptive else self.eta

    def _log_weights(self, eta) -> np.ndarray:
        """(N, n_pools) ln w: ln pi - eta L, normalised; where eta = inf, the prior over the members of least loss."""
        gap = self.L - self.L.min(axis=0, keepdims=True)
        if self.adaptive and not np.isfinite(eta).all():
            finite = np.isfinite(eta)
            z = np.where(finite, -np.where(finite, eta, 0.0) * gap, np.where(gap > 0, -np.inf, 0.0))
        else:
            z = -eta * gap  # eta: a number, or (n_pools,) broadcast over the members
        z = z + self.log_prior[:, None]
        z = z - z.max(axis=0, keepdims=True)
        return z - np.log(np.exp(z).sum(axis=0, keepdims=True))

    def _weights(self) -> np.ndarray:
        return np.exp(self._log_weights(self._rate()))

    def step(self, Y_t, c_t=None, rho_t=None, awake_t=None) -> np.ndarray:
        """Combine the members' predictions ``Y_t`` (N, n) at step t; first take in the cumulants ``c_t`` (n,) of the
        transition t-1 -> t (and, off-policy, its ratios ``rho_t`` (n,), >= 0), completing the targets of step
        t - h_j.  ``awake_t`` (N,) bool: the members taking part (None: all).  Returns yhat_t (n,)."""
        Y_t = np.asarray(Y_t, dtype=np.float64)
        if Y_t.shape != (self.N, self.n):
            raise ValueError(f"Hedge.step: member predictions must have shape ({self.N}, {self.n}), got {Y_t.shape}")
        everyone = True
        if awake_t is not None:
            awake = np.asarray(awake_t)
            if awake.shape != (self.N,) or awake.dtype != bool or not awake.any():
                raise ValueError(f"Hedge.step: awake_t must be {self.N} booleans with at least one True, got "
                                 f"{awake_t!r}")
            everyone = bool(awake.all())
            if not everyone:  # an asleep member's row is not read: zero it, so no NaN or stale value leaks in
                Y_t = np.where(awake[:, None], Y_t, 0.0)
        self.t += 1
        t = self.t
        if not everyone:
            self._last_asleep = t
        if t > 0:
            c = np.asarray(c_t, dtype=np.float64).reshape(-1)
            if c.shape != (self.n,):
                raise ValueError(f"Hedge.step: cumulants must have shape ({self.n},), got {c.shape}")
            # the partial returns of steps s = t-1, t-2, ... gain gamma^{t-1-s} b c_t
            ages = np.arange(min(t, self.H))
            slots = (t - 1 - ages) % self.H
            live = ages[:, None] < self.h[None, :]
            gain = self._gpow[ages] * (self.b * c)[None, :]
            if rho_t is not None:
                rho = np.asarray(rho_t, dtype=np.float64).reshape(-1)
                if rho.shape != (self.n,) or np.any(~(rho >= 0)) or not np.all(np.isfinite(rho)):
                    raise ValueError(f"Hedge.step: rho must be {self.n} finite ratios >= 0, got {rho_t!r}")
                if self.control_variate is not None:  # + gamma^k (W_{s,k} - W_{s,k+1}) V_{s+k}, k = t - 1 - s
                    cv = self._gpow[ages] * self._W[slots] * (1.0 - rho)[None, :] * live
                    self._Q[slots] += cv[:, None, :] * self._V[(t - 1) % self.H][None, :, :]
                self._W[slots] *= np.where(live, rho[None, :], 1.0)  # W_{s,k} = W_{s,k-1} rho_{s+k}, k = t - s
                gain = gain * self._W[slots]  # gamma^{k-1} W_{s,k} b c_{s+k}
            self._P[slots] += np.where(live, gain, 0.0)
        self._eta = self._rate()
        self._logw = self._log_weights(self._eta)  # this step's weights, also AdaHedge's for the targets completing now
        w = np.exp(self._logw)
        if not everyone:  # the combination is over the awake members, their weights renormalised
            wa = np.where(awake[:, None], w, 0.0)
            w = wa / wa.sum(axis=0, keepdims=True)
        self.weights = w
        y = np.einsum("ij,ij->j", w[:, self.pools], Y_t)
        if self.control_variate is not None:
            V_t = Y_t if self.control_variate == "member" else np.broadcast_to(y, Y_t.shape)
        if t > 0:
            self._complete(t, y, V_t if self.control_variate is not None else None)
        slot = t % self.H
        self._Y[slot] = Y_t
        self._P[slot] = 0.0
        self._W[slot] = 1.0
        self._A[slot] = True if everyone else awake
        if self.control_variate is not None:
            self._V[slot] = V_t
            self._Q[slot] = 0.0
        return y

    def _complete(self, t: int, y_t: np.ndarray, V_t: np.ndarray | None = None) -> None:
        """Targets of steps s = t - h_j (one per GVF whose horizon has just passed): G = P_s + gamma^h W yhat_t; with
        control variates, per member, G_i = P_s + Q_{s,i} + gamma^h W V_{t,i}."""
        s = t - self.h
        done = s >= 0
        if not done.any():
            return
        j = np.flatnonzero(done)
        slots = s[j] % self.H
        if V_t is None:
            G = self._P[slots, j] + self._gamma_h[j] * self._W[slots, j] * y_t[j]  # W = 1 on-policy: x * 1.0 is x
            G = G[None, :]
        else:  # (N, len(j))
            G = (self._P[slots, j] + self._Q[slots, :, j].T
                 + self._gamma_h[j] * self._W[slots, j] * V_t[:, j])
        self.n_targets[j] += 1
        loss = (self._Y[slots, :, j].T - G) ** 2 / self.scale[None, j]  # (N, len(j))
        inc = np.zeros((self.N, self.n_pools))
        # the members asleep at each target's step s, (len(j), N): looked up only if someone slept since the oldest s
        asleep = ~self._A[slots] if self._last_asleep >= int(s[j].min()) else None
        if asleep is None or not asleep.any():
            np.add.at(inc, (slice(None), self.pools[j]), loss)
        else:  # specialists: a member asleep at s is charged the Hedge loss of those awake at s (module docstring)
            w = np.exp(self._logw)[:, self.pools[j]]  # (N, len(j)): the current weights of each target's pool
            wa = np.where(asleep.T, 0.0, w)
            h = (wa * loss).sum(axis=0) / wa.sum(axis=0)
            np.add.at(inc, (slice(None), self.pools[j]), np.where(asleep.T, h[None, :], loss))
        if self.adaptive:
            self._mixability_gap(inc, slice(None) if j.size == self.n else np.unique(self.pools[j]))
        self.L = self.decay * self.L + inc

    def _mixability_gap(self, loss: np.ndarray, pools) -> None:
        """Delta_p += h - m for the pools that received losses ``loss`` (N, n_pools) this step, under the weights of
        this step (AdaHedge's recursion, module docstring)."""
        logw = self._logw[:, pools]
        l = loss[:, pools]
        w = np.exp(logw)  # the weights over every member (asleep ones carry the Hedge loss: the specialists' game)
        h = (w * l).sum(axis=0)
        eta = self._eta[pools]
        ftl = np.isinf(eta)
        e = np.where(ftl, 1.0, eta)  # any finite rate where eta = inf: that column is replaced below
        z = logw - e * l
        zmax = z.max(axis=0)
        m = -(zmax + np.log(np.exp(z - zmax).sum(axis=0))) / e
        if ftl.any():  # eta = inf: the mix loss is the least loss on the weights' support
            m = np.where(ftl, np.where(w > 0, l, np.inf).min(axis=0), m)
        self.Delta[pools] += np.maximum(h - m, 0.0)  # >= 0 by Jensen; the max only clips rounding

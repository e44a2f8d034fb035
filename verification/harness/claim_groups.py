"""Which runs judge which claims: the campaigns that requirements' claims share.

A claim (:mod:`.claims`) names its campaign (``campaign = "MIS-001"``; default its own uid). Every
claim of one campaign is judged on the same runs: run ``index`` of task ``task`` is the envelope
point ``sample(claim, envelope, seed, index, stream=(task,))`` under the members' common scenario
plan, judged by every member's criterion. So the members must state one frozen distribution (the
same box, kinds and reasons), the same seed, and the same scenarios (base, controller parameters,
controllers, duration; a member may cover fewer tasks). A requirement whose box differs (a face of
the shared box, such as truth = nominal) is a campaign of its own.

A parent's claim (``shares``) splits its ``p_max`` over the campaigns of its children: its keys
must be exactly the campaigns its children's claims name, and every child judged on runs must
state a claim.

:func:`check_claim_groups` returns every problem (the requirement loader raises them);
:func:`claim_campaigns` lists the campaigns, one per (campaign, task, controller).
"""

from __future__ import annotations

from dataclasses import dataclass

from .claims import Claim, derived_seed

__all__ = ["ClaimCampaign", "campaign_name", "campaign_seed", "check_claim_groups", "claim_campaigns", "members_of"]


@dataclass(frozen=True)
class ClaimCampaign:
    """One statistical campaign: the runs of one campaign name on one task and controller.

    Attributes
    ----------
    name : str
        The campaign name (a uid).
    task : int
        Task number.
    controller : str
    members : tuple of str
        Uids whose claims are judged on these runs (requirement order).
    seed : int
        The campaign seed (stated in the members' claims, else derived from ``name``).
    """

    name: str
    task: int
    controller: str
    members: tuple
    seed: int

    @property
    def key(self) -> str:
        """``NAME/task<T>/<controller>``: the campaign's label in the evidence and the runs file."""
        return f"{self.name}/task{self.task}/{self.controller}"


def campaign_name(req) -> str:
    """The campaign a requirement's claim belongs to (its ``campaign``, else its uid)."""
    return req.claim.campaign or req.uid


def campaign_seed(claim: Claim, name: str) -> int:
    """The stated seed of a campaign's claims, else :func:`~.claims.derived_seed` of its name."""
    return derived_seed(name) if claim.seed is None else claim.seed


def members_of(reqs) -> dict:
    """Campaign name -> the requirements judged on its runs (requirement order)."""
    out: dict = {}
    for r in reqs:
        if r.claim is not None and not r.claim.shares:
            out.setdefault(campaign_name(r), []).append(r)
    return out


def _plan_key(plan) -> tuple:
    return (
        repr(sorted(plan.base.items())),
        repr(sorted(plan.params.items())),
        repr(sorted((k, sorted(v.items())) for k, v in plan.task_params.items())),
        plan.controllers,
        plan.duration_s,
        repr(sorted(plan.nominal.items())),  # the campaign runs the shared nominal point once
    )


def check_claim_groups(reqs) -> list:
    """Every problem of the claims across requirements, as (file, uid, field, message) tuples.

    Parameters
    ----------
    reqs : RequirementSet
        Linked requirements (parents known).
    """
    problems = []
    for r in reqs:
        c = r.claim
        if c is None or c.shares:
            continue
        if r.criterion is None or r.plan is None or not r.plan.pairs:
            problems.append(
                (
                    r.file,
                    r.uid,
                    "claim",
                    "a claim judged on runs needs an acceptance criterion and scenarios (tasks, controllers); "
                    "allowed for a parent: shares = { campaign = share }",
                )
            )
        elif r.plan.variants:
            problems.append(
                (r.file, r.uid, "claim", "a claim is judged on one run per sample; scenarios.variants are not allowed")
            )
    for name, group in members_of(reqs).items():
        first = group[0]
        for r in group[1:]:
            if r.claim.distribution != first.claim.distribution:
                problems.append(
                    (
                        r.file,
                        r.uid,
                        "claim.distribution",
                        f"differs from {first.uid}'s in campaign {name!r}: one campaign has one frozen "
                        f"distribution (another box is a campaign of its own: campaign = {r.uid!r})",
                    )
                )
            if r.claim.seed != first.claim.seed:
                problems.append(
                    (r.file, r.uid, "claim.seed", f"differs from {first.uid}'s in campaign {name!r}; allowed: one seed")
                )
            if r.plan is not None and first.plan is not None and _plan_key(r.plan) != _plan_key(first.plan):
                problems.append(
                    (
                        r.file,
                        r.uid,
                        "scenarios",
                        f"differ from {first.uid}'s (base, params, task_params, controllers, duration_s, nominal) in "
                        f"campaign {name!r}: the runs of one campaign are one scenario per sample",
                    )
                )
    campaigns = set(members_of(reqs))
    for r in reqs:
        if r.claim is None or not r.claim.shares:
            continue
        kids = [reqs[k] for k in reqs.children(r.uid)]
        for k in kids:
            if k.criterion is not None and k.claim is None:
                problems.append(
                    (
                        r.file,
                        r.uid,
                        "claim.shares",
                        f"child {k.uid} is judged on runs and states no claim; allowed: every such child has one",
                    )
                )
        want = {campaign_name(k) for k in kids if k.claim is not None and not k.claim.shares}
        got = {n for n, _ in r.claim.shares}
        for n in sorted(got - want):
            why = "no child's claim names it" if n not in campaigns else "it is not a campaign of this one's children"
            problems.append((r.file, r.uid, f"claim.shares.{n}", f"{why}; allowed: {', '.join(sorted(want))}"))
        for n in sorted(want - got):
            problems.append(
                (r.file, r.uid, "claim.shares", f"no share for campaign {n!r} of its children; every one needs one")
            )
    return problems


def claim_campaigns(reqs, only=None) -> list:
    """The campaigns of the claims, one per (campaign, task, controller), sorted by key.

    Parameters
    ----------
    reqs : RequirementSet
        Validated (:func:`check_claim_groups` found nothing).
    only : iterable of str, optional
        Keep the campaigns with a member (or, for a parent in ``only``, a share) among these uids.
    """
    want = None
    if only:
        want = set(only)
        for u in only:
            c = reqs[u].claim
            if c is not None and c.shares:
                want |= {r.uid for n, _ in c.shares for r in members_of(reqs).get(n, [])}
    out = []
    for name, group in members_of(reqs).items():
        if want is not None and not want & {r.uid for r in group}:
            continue
        seed = campaign_seed(group[0].claim, name)
        pairs = []
        for r in group:
            pairs += [p for p in r.plan.pairs if p not in pairs]
        for task, ctrl in pairs:
            mem = tuple(r.uid for r in group if (task, ctrl) in r.plan.pairs and (want is None or r.uid in want))
            if mem:
                out.append(ClaimCampaign(name, task, ctrl, mem, seed))
    return sorted(out, key=lambda c: c.key)

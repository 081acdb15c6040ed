"""The solid Newton's Jacobian reuse and retry order (fsi.solid.newton), no FEM."""

from __future__ import annotations

from fsi.solid.newton import ATTEMPTS, JacobianReuse


def test_kept_jacobian_serves_lag_iterations_then_is_rebuilt():
    """Where allowed, a Jacobian built at one iteration serves the next lag - 1 (it then
    counts lag), then is built anew; each substep counts its own; renew and expire make
    the next iteration build one."""
    reuse = JacobianReuse(3)
    kept = [reuse.keep(0, True) for _ in range(7)]
    assert kept == [False, True, True, False, True, True, False]
    assert reuse.keep(1, True) is False and reuse.kept is False  # substep 1: its own
    assert reuse.keep(1, True) is True and reuse.kept is True
    reuse.expire(1)
    assert reuse.keep(1, True) is False
    assert reuse.keep(0, True) is True
    reuse.renew()
    assert [reuse.keep(0, True), reuse.keep(1, True)] == [False, False]


def test_no_reuse_where_not_allowed():
    """Not allowed (no prescribed motion, an implicit load, an exact attempt): a new
    Jacobian at every iteration, and the count starts again."""
    reuse = JacobianReuse(5)
    assert not any(reuse.keep(0, False) for _ in range(6))
    assert reuse.keep(0, True) is True  # the last one built counts as one use


def test_attempts_in_order():
    """As configured first (a kept Jacobian allowed), then exact Newton only after a
    kept Jacobian failed, then exact with a backtracking line search, the one retry."""
    first, exact, searched = ATTEMPTS
    assert not first.exact and not first.after_kept and not first.retry
    assert first.line_search is None and first.max_it == 0
    assert exact.exact and exact.after_kept and not exact.retry and exact.line_search is None
    assert searched.exact and not searched.after_kept and searched.retry
    assert searched.line_search == "bt" and searched.max_it == 100

"""Tests of nnverify.certify.delta: the independent exact verifier accepts true certificates and
rejects tampered ones."""

from __future__ import annotations

import dataclasses

import flint
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.geometry.actionset import action_set, load_action_set
from nnverify.certify.delta import (
    PolarCertificate,
    PolygonCertificate,
    verify_polar_certificate,
)
from nnverify.errors import NotCertified
from nnverify.geometry.polar import max_norm_polar
from nnverify.geometry.voronoi import delta, verify_delta_certificate


def cross(m, a=1):
    return [[0] * m] + [[s * a if k == i else 0 for k in range(m)] for i in range(m) for s in (1, -1)]


@st.composite
def rational_sets(draw, min_m=2):
    m = draw(st.integers(min_m, 4))
    n = draw(st.integers(0, 10))
    extra = draw(st.lists(st.tuples(*[st.integers(-5, 5)] * m), min_size=n, max_size=n))
    return cross(m, 6) + [list(p) for p in extra]


@settings(max_examples=40)
@given(rational_sets())
def test_certificate_reverifies(pts):
    U = action_set(pts)
    res = delta(U, exact=True)
    assert verify_delta_certificate(U, res.certificate) == res.value_sq_exact


@settings(max_examples=25)
@given(rational_sets(min_m=3), st.data())
def test_dropped_facet_rejected(pts, data):
    U = action_set(pts)
    cert = delta(U, exact=True).certificate
    k = data.draw(st.integers(0, len(cert.facets) - 1))
    facets = cert.facets[:k] + cert.facets[k + 1:]
    bad = dataclasses.replace(cert, facets=facets, argmax=0)
    with pytest.raises(NotCertified):
        verify_delta_certificate(U, bad)


@settings(max_examples=25)
@given(rational_sets(min_m=3), st.data())
def test_perturbed_normal_rejected(pts, data):
    U = action_set(pts)
    cert = delta(U, exact=True).certificate
    k = data.draw(st.integers(0, len(cert.facets) - 1))
    i = data.draw(st.integers(0, U.dimension - 1))
    eps = flint.fmpq(data.draw(st.sampled_from([1, -1])), 10**data.draw(st.integers(3, 30)))
    a, T = cert.facets[k]
    a2 = tuple(c + eps if t == i else c for t, c in enumerate(a))
    facets = cert.facets[:k] + ((a2, T),) + cert.facets[k + 1:]
    with pytest.raises(NotCertified):
        verify_delta_certificate(U, dataclasses.replace(cert, facets=facets))


def test_other_tampering_rejected():
    U = action_set(cross(3) + [[flint.fmpq(3, 4)] * 3])
    cert = delta(U, exact=True).certificate
    # wrong value
    with pytest.raises(NotCertified, match="value"):
        verify_delta_certificate(U, dataclasses.replace(cert, value_sq=cert.value_sq + flint.fmpq(1, 10**40)))
    # wrong argmax
    others = [k for k, (a, _) in enumerate(cert.facets)
              if sum((c * c for c in a), flint.fmpq(0)) != cert.value_sq]
    with pytest.raises(NotCertified, match="argmax"):
        verify_delta_certificate(U, dataclasses.replace(cert, argmax=others[0]))
    # duplicated facet (a duplicate closes every ridge of a plain simplex complex)
    with pytest.raises(NotCertified, match="repeats"):
        verify_delta_certificate(U, dataclasses.replace(cert, facets=cert.facets + cert.facets[:1]))
    # claimed tight set wrong
    a, T = cert.facets[0]
    with pytest.raises(NotCertified, match="tight"):
        verify_delta_certificate(U, dataclasses.replace(cert, facets=((a, T[:-1]),) + cert.facets[1:]))
    # certificate of another set
    V = action_set(cross(3) + [[1, 1, 2]])
    with pytest.raises(NotCertified):
        verify_delta_certificate(V, cert)
    # wrong form / dimension / type
    with pytest.raises(NotCertified):
        verify_polar_certificate([[1, 0, 0]], cert, form="points")
    with pytest.raises(NotCertified):
        verify_delta_certificate(U, "not a certificate")
    with pytest.raises(NotCertified):
        verify_delta_certificate(action_set(cross(2)), cert)


def test_half_of_a_polytope_is_not_enough():
    # two antipodal facet lists of the octahedron's polar: the 4 facets with x3 > 0 are genuine
    # and pairwise adjacent but not closed: rejected
    U = action_set(cross(3))
    cert = delta(U, exact=True).certificate
    upper = tuple(f for f in cert.facets if f[0][2] > 0)
    with pytest.raises(NotCertified, match="ridge"):
        verify_delta_certificate(U, dataclasses.replace(cert, facets=upper, argmax=0))


def test_non_simplicial_faces_required():
    # cuboctahedron-type polar hull has non-simplicial facets (squares): dropping the face data
    # leaves those ridges unproven
    U = action_set(cross(3) + [[s1, s2, s3] for s1 in (1, -1) for s2 in (1, -1) for s3 in (1, -1)])
    res = delta(U, exact=True)
    assert verify_delta_certificate(U, res.certificate) == res.value_sq_exact
    if res.certificate.faces:
        with pytest.raises(NotCertified, match="no facet list"):
            verify_delta_certificate(U, dataclasses.replace(res.certificate, faces={}))
        key = next(iter(res.certificate.faces))
        faces = dict(res.certificate.faces)
        faces[key] = faces[key][:-1]
        with pytest.raises(NotCertified):
            verify_delta_certificate(U, dataclasses.replace(res.certificate, faces=faces))


def test_polar_points_form_and_algebraic():
    Q = [[1, 0], [-1, 0], [0, 1], [0, -1], [0, 0]]
    r = max_norm_polar(Q, exact=True)
    assert verify_polar_certificate(Q, r.certificate) == 2
    h = sp.sqrt(3) / 2
    U = action_set([[0, 0], [0, 1], [h, -sp.Rational(1, 2)], [-h, -sp.Rational(1, 2)]])
    res = delta(U, exact=True)
    assert res.certificate.arithmetic == "algebraic" and not res.certificate.numeric_decisions
    assert sp.simplify(verify_delta_certificate(U, res.certificate) - 1) == 0


def test_float_action_set_certificate():
    rng = np.random.default_rng(3)
    X = np.vstack([[0, 0, 0], rng.normal(size=(300, 3))])
    res = delta(X, exact=True)
    assert verify_delta_certificate(X, res.certificate) == res.value_sq_exact
    assert res.value == pytest.approx(delta(X).value, rel=1e-12)


def test_kkd_certificate(peer_cases):
    U = load_action_set(peer_cases / "cdd_kkd18_4.json")
    res = delta(U, exact=True)
    assert isinstance(res.certificate, PolarCertificate)
    assert verify_delta_certificate(U, res.certificate) == res.value_sq_exact


# ---- 2-D polygon certificates ----------------------------------------------------------------


def pentagon():
    # rational points near a regular pentagon (exact rationals), plus zero
    import math

    pts = [[0, 0]]
    for k in range(5):
        t = 2 * math.pi * k / 5 + 0.1
        pts.append([flint.fmpq(round(1000 * math.cos(t)), 1000), flint.fmpq(round(1000 * math.sin(t)), 1000)])
    return action_set(pts)


def test_polygon_certificate_and_tampering():
    U = pentagon()
    res = delta(U, exact=True)
    cert = res.certificate
    assert isinstance(cert, PolygonCertificate)
    assert verify_delta_certificate(U, cert) == res.value_sq_exact
    hull = cert.hull
    # a cyclic shift of the hull is the same polygon (argmax shifts with it)
    shifted = dataclasses.replace(cert, hull=hull[1:] + hull[:1], argmax=(cert.argmax - 1) % len(hull))
    assert verify_delta_certificate(U, shifted) == res.value_sq_exact
    # the pentagram order: every step turns left with 0 on the left, but it winds twice
    star = tuple(hull[(2 * i) % 5] for i in range(5))
    with pytest.raises(NotCertified, match="wind"):
        verify_delta_certificate(U, dataclasses.replace(cert, hull=star))
    with pytest.raises(NotCertified):
        verify_delta_certificate(U, dataclasses.replace(cert, hull=hull[::-1]))
    with pytest.raises(NotCertified):  # dropped vertex: that point lies outside
        verify_delta_certificate(U, dataclasses.replace(cert, hull=hull[:-1], argmax=0))
    with pytest.raises(NotCertified):
        verify_delta_certificate(U, dataclasses.replace(cert, hull=hull + hull[:1]))
    with pytest.raises(NotCertified, match="value"):
        verify_delta_certificate(U, dataclasses.replace(cert, value_sq=cert.value_sq * 2))


@settings(max_examples=30)
@given(st.integers(0, 10**6), st.integers(5, 300))
def test_polygon_certificates_random(seed, p):
    rng = np.random.default_rng(seed)
    X = np.vstack([[0.0, 0.0], rng.normal(size=(p, 2))])
    try:
        res = delta(X, exact=True)
    except Exception as exc:  # (A1) may fail for few points
        from nnverify.geometry.voronoi import UnboundedCell

        assert isinstance(exc, UnboundedCell)
        return
    assert verify_delta_certificate(X, res.certificate) == res.value_sq_exact
    # the polygon path agrees with the general exact algorithm
    from nnverify.numbers.backends import make_arith
    from nnverify.geometry.polar_exact import ExactSystem, argmax_norm, exact_hull

    U = action_set(X, exact=True)
    G = [tuple(r) for r in U.exact_rational_points()[1:]]
    h = [sum((c * c for c in r), flint.fmpq(0)) / 2 for r in G]
    hull = exact_hull(ExactSystem(G, h, make_arith("rational")))
    assert argmax_norm(hull.facets, make_arith("rational"))[1] == res.value_sq_exact
    assert len(hull.facets) == len(res.vertices)


# ---- dual (polar-hull) completeness proofs --------------------------------------------------


def cube_signs(m):
    import itertools

    return [[0] * m] + [list(s) for s in itertools.product((1, -1), repeat=m)]


def test_dual_certificate_cross7():
    # U = {0} + {+-1}^7: V_U(0) = {||x||_1 <= 7/2}, 14 vertices; conv(Q) is a 7-cube whose
    # facets have 64 points each, so completeness is proven through the polar hull
    U = action_set(cube_signs(7))
    res = delta(U, exact=True)
    assert res.exact == sp.Rational(7, 2)
    assert len(res.vertices) == 14
    cert = res.certificate
    assert cert.dual is not None and len(cert.dual) == 2**7
    assert verify_delta_certificate(U, cert) == sp.Rational(49, 4)
    # dropping a vertex: its index disappears, the claimed polar hull no longer matches
    with pytest.raises(NotCertified):
        verify_delta_certificate(U, dataclasses.replace(cert, facets=cert.facets[1:], argmax=0))
    # dropping a facet of the polar hull breaks its ridge closure
    with pytest.raises(NotCertified, match="ridge"):
        verify_delta_certificate(U, dataclasses.replace(cert, dual=cert.dual[1:]))
    # a dual facet claimed with the wrong point
    j, S = cert.dual[0]
    other = next(k for k, _ in cert.dual if k != j)
    with pytest.raises(NotCertified):
        verify_delta_certificate(U, dataclasses.replace(cert, dual=((other, S),) + cert.dual[1:]))


@pytest.mark.slow
def test_peer_cross_polytopes(peer_cases):
    for name in ("cdd_cross8.json", "cdd_cross10.json"):
        U = load_action_set(peer_cases / name)
        res = delta(U, exact=True)
        assert res.exact == 1 and len(res.vertices) == 2 * U.dimension
        assert verify_delta_certificate(U, res.certificate) == 1


def test_checker_derives_its_floats_and_requires_the_origin_at_row_0():
    """The checker trusts nothing the ActionSet computed: wrong float images change nothing, and a
    set whose row 0 is not the zero action is refused."""
    import types

    from nnverify.certify.delta import verify_delta_certificate as checker
    from nnverify.errors import CertificateRejected

    U = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    cert = delta(U, exact=True).certificate
    forged_floats = types.SimpleNamespace(points=U.points * 3.0, exact_points=U.exact_points,
                                          arithmetic=U.arithmetic, size=U.size)
    assert checker(forged_floats, cert) == flint.fmpq(1, 2)
    shifted = types.SimpleNamespace(points=U.points[::-1], exact_points=tuple(reversed(U.exact_points)),
                                    arithmetic=U.arithmetic, size=U.size)
    with pytest.raises(CertificateRejected, match="row 0"):
        checker(shifted, cert)


@settings(max_examples=40, deadline=None)
@given(st.integers(3, 7), st.integers(0, 10**6), st.sampled_from([1e-7, 1e-10, 1e-13]))
def test_polygon_argmax_is_exact_for_near_parallel_edges(k, seed, jitter):
    """Nearly collinear neighbouring actions (badly cancelling determinants): the certified delta^2
    equals the exact maximum over all vertices of V_U(0), found by brute force."""
    import itertools
    import math
    import random

    rnd = random.Random(seed)
    pts = [[0, 0]]
    for i in range(k):
        a = 2 * math.pi * i / k + (jitter * rnd.uniform(-1, 1) if i % 2 else 0.0)
        r = rnd.choice([1.0, 1.0 + 1e-9, 3.0])
        pts.append([r * math.cos(a), r * math.sin(a)])
    pts.append([pts[1][0] * (1 + jitter), pts[1][1] * (1 + jitter) + jitter])  # a near-duplicate direction
    U = action_set(pts)
    d = delta(U, exact=True)
    assert verify_delta_certificate(U, d.certificate) == d.value_sq_exact
    # brute force: every pair of bisector lines, keep the points inside the cell
    Q = [tuple(flint.fmpq(*float(c).as_integer_ratio()) for c in p) for p in U.points[1:]]
    best = flint.fmpq(0)
    for a, b in itertools.combinations(Q, 2):
        det = a[0] * b[1] - a[1] * b[0]
        if det == 0:
            continue
        ha, hb = (a[0] ** 2 + a[1] ** 2) / 2, (b[0] ** 2 + b[1] ** 2) / 2
        x = ((ha * b[1] - hb * a[1]) / det, (a[0] * hb - b[0] * ha) / det)
        if all(q[0] * x[0] + q[1] * x[1] <= (q[0] ** 2 + q[1] ** 2) / 2 for q in Q):
            best = max(best, x[0] ** 2 + x[1] ** 2)
    assert best == d.value_sq_exact

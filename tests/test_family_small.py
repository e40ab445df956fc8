"""Tests of nnverify.certify.family_small (small facet families in Python integers): the same
verdicts as the batched integer check of nnverify.certify.family_int on true and tampered
certificates, and closed cases of each rejection."""

from __future__ import annotations

import dataclasses
import itertools

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnverify.certify.delta_int as delta_int
import nnverify.certify.family_int as fi
from nnverify.certify.family_small import check_small_family, small_rows
from nnverify.errors import NotCertified
from nnverify.geometry.actionset import action_set
from nnverify.geometry.voronoi import delta, verify_delta_certificate


def _cross(m, a=6):
    return [[0] * m] + [[s * a if k == i else 0 for k in range(m)] for i in range(m) for s in (1, -1)]


@st.composite
def _tampered(draw):
    m = draw(st.integers(3, 4))
    extra = draw(st.lists(st.tuples(*[st.integers(-5, 5)] * m), max_size=8))
    c = draw(st.sampled_from([0, 2, 3, 6]))  # cube corners: non-simplicial facets (primal or dual face lists)
    pts = _cross(m) + [list(p) for p in extra] + ([list(v) for v in itertools.product((c, -c), repeat=m)] if c else [])
    U = action_set(pts)
    cert = delta(U, exact=True).certificate
    how = draw(st.sampled_from(["none", "drop", "normal", "tight", "dup", "face", "dual_face"]))
    k = draw(st.integers(0, len(cert.facets) - 1))
    a, T = cert.facets[k]
    if how == "drop":
        cert = dataclasses.replace(cert, facets=cert.facets[:k] + cert.facets[k + 1:], argmax=0)
    elif how == "normal":
        eps = flint.fmpq(draw(st.sampled_from([1, -1])), 10 ** draw(st.integers(2, 12)))
        cert = dataclasses.replace(cert, facets=cert.facets[:k] + ((tuple(c + eps * (t == 0) for t, c in enumerate(a)), T),) + cert.facets[k + 1:])
    elif how == "tight":
        cert = dataclasses.replace(cert, facets=cert.facets[:k] + ((a, T[:-1]),) + cert.facets[k + 1:])
    elif how == "dup":
        cert = dataclasses.replace(cert, facets=cert.facets + cert.facets[k:k + 1])
    elif how == "face" and cert.faces:
        key = sorted(cert.faces)[k % len(cert.faces)]
        faces = dict(cert.faces)
        faces[key] = faces[key][:-1]
        cert = dataclasses.replace(cert, faces=faces)
    elif how == "dual_face" and cert.dual_faces:
        key = sorted(cert.dual_faces)[k % len(cert.dual_faces)]
        faces = dict(cert.dual_faces)
        b, S = faces[key][0]
        faces[key] = ((b, S[:-1]),) + tuple(faces[key][1:])
        cert = dataclasses.replace(cert, dual_faces=faces)
    return U, cert


def _verdict(U, cert):
    try:
        return ("ok", verify_delta_certificate(U, cert))
    except NotCertified:
        return ("rejected", None)


@settings(max_examples=60, deadline=None)
@given(_tampered())
def test_small_and_batched_checks_agree(case):
    U, cert = case
    saved = delta_int.SMALL_FAMILY_ENTRIES
    try:
        delta_int.SMALL_FAMILY_ENTRIES = 10 ** 9  # every family and face in Python integers
        small = _verdict(U, cert)
        delta_int.SMALL_FAMILY_ENTRIES = -1  # every one batched
        batched = _verdict(U, cert)
    finally:
        delta_int.SMALL_FAMILY_ENTRIES = saved
    assert small == batched


def test_small_family_closed_cases():
    # points q_j = a_j / b_j: the square's corners (+-1, +-1), facets x = +-1, y = +-1
    A, b, keys = [[1, 1], [1, -1], [-1, 1], [-1, -1]], [1, 1, 1, 1], [0, 1, 2, 3]
    E, d = [[1, 0], [0, 1], [-1, 0], [0, -1]], [1, 1, 1, 1]
    good = [(0, 1), (0, 2), (2, 3), (1, 3)]
    check_small_family(A, b, keys, E, d, good, 2, "t", lambda k, T: [])
    with pytest.raises(fi.CertificateRejected, match="tight set"):
        check_small_family(A, b, keys, E, d, good[:3] + [(1,)], 2, "t", lambda k, T: [])
    with pytest.raises(fi.CertificateRejected, match="do not span"):
        check_small_family(A, b, keys, E + [[1, 1]], d + [2], good + [(0,)], 2, "t", lambda k, T: [])
    with pytest.raises(fi.CertificateRejected, match="no other listed facet"):
        check_small_family(A, b, keys, E[:3], d[:3], good[:3], 2, "t", lambda k, T: [])
    with pytest.raises(fi.CertificateRejected, match="outside"):
        check_small_family(A, b, keys, [[2, 0]] + E[1:], d, good, 2, "t", lambda k, T: [])
    with pytest.raises(fi.CertificateRejected, match="repeats"):
        check_small_family(A, b, keys, E + E[:1], d + d[:1], good + good[:1], 2, "t", lambda k, T: [])
    # a non-simplicial facet's ridges come from the caller: a ridge in no other facet is rejected
    A2, b2, keys2, big = A + [[1, 0]], b + [1], keys + [4], [(0, 1, 4), (0, 2), (2, 3), (1, 3)]
    check_small_family(A2, b2, keys2, E, d, big, 2, "t", lambda k, T: [(0,), (1,)])
    with pytest.raises(fi.CertificateRejected, match="no other listed facet"):
        check_small_family(A2, b2, keys2, E, d, big, 2, "t", lambda k, T: [(0,), (4,)])


def test_small_rows_are_exact():
    rows = [(flint.fmpq(1, 2), flint.fmpq(-2, 3)), (flint.fmpq(3), flint.fmpq(0))]
    A, b = small_rows(rows)
    assert A == [[3, -4], [3, 0]] and b == [6, 1]
    assert all(flint.fmpq(x, bj) == c for r, a, bj in zip(rows, A, b) for c, x in zip(r, a))
    with pytest.raises(TypeError):
        small_rows([(0.5, 1)])
    assert np.array_equal(np.array(A), np.array([[3, -4], [3, 0]]))

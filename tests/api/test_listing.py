"""``GET /api/demonstrations`` lists without preparing, survives a concurrent delete, and the
caches are bounded: prepared demonstrations (``PREPARED_CACHE``), parsed ones and their
identities (``DEMONSTRATION_CACHE``)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

import app.service.catalogue as catalogue_module
from api.support import DEMO1, make_settings
from app.lru import LruCache
from app.service import PlanningService
from app.service.catalogue import Upload


def _upload(name: str) -> Upload:
    return Upload(
        (DEMO1 / "joint_angles.csv").read_text(),
        (DEMO1 / "object_poses.csv").read_text(),
        (DEMO1 / "task.json").read_text(),
        name,
    )


@pytest.fixture
def service(tmp_path: Path) -> Iterator[PlanningService]:
    svc = PlanningService(make_settings(tmp_path, prepared_cache=2))
    yield svc
    svc.close()


def test_listing_prepares_nothing(
    service: PlanningService, monkeypatch: pytest.MonkeyPatch
) -> None:
    fresh = PlanningService(service.settings, storage=service.storage)  # empty caches
    try:

        def refuse(*args: object, **kwargs: object) -> None:
            raise AssertionError("a listing prepared a demonstration")

        monkeypatch.setattr(catalogue_module, "prepare_demonstration", refuse)
        listed = fresh.catalogue.listing()
        assert [r.id for r, _ in listed] == [r.id for r in fresh.list_demonstrations()]
        # The identity is the one a preparation finds.
        monkeypatch.undo()
        for record, identity in listed:
            prepared = fresh.prepared(record.id)
            assert identity.kind == prepared.kind
            assert identity.tool == prepared.tool
            assert identity.recognition == prepared.recognition
    finally:
        fresh.close()


def test_a_demonstration_deleted_while_listing_is_left_out(
    service: PlanningService, monkeypatch: pytest.MonkeyPatch
) -> None:
    doomed = service.catalogue.add(_upload("doomed"))
    fresh = PlanningService(service.settings, storage=service.storage)
    try:
        list_rows = service.storage.list_demonstrations

        def rows_then_delete() -> list:
            rows = list_rows()
            assert service.storage.delete_demonstration(doomed.id)  # before its texts are read
            return rows

        monkeypatch.setattr(fresh.storage, "list_demonstrations", rows_then_delete)
        ids = [r.id for r, _ in fresh.catalogue.listing()]
        assert doomed.id not in ids
        assert ids  # the others are listed
    finally:
        fresh.close()


def test_the_prepared_cache_keeps_the_most_recent(service: PlanningService) -> None:
    ids = [r.id for r in service.list_demonstrations()][:3]
    assert len(ids) == 3
    first = service.prepared(ids[0])
    service.prepared(ids[1])
    assert service.prepared(ids[0]) is first  # kept, and now the most recent
    service.prepared(ids[2])  # drops ids[1], the least recently used
    cache = service.catalogue._prepared
    assert len(cache) == 2
    assert cache.get((ids[1], None)) is None
    assert cache.get((ids[0], None)) is first


def test_parsed_demonstrations_and_identities_are_bounded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """More recordings than ``demonstration_cache``: every one is still listed, with the same
    identity, without preparing any, and the caches hold the bound only."""
    svc = PlanningService(make_settings(tmp_path, demonstration_cache=2))
    try:
        for i in range(2):
            svc.catalogue.add(_upload(f"upload {i}"))
        rows = svc.storage.list_demonstrations()
        assert len(rows) > 3  # the shipped ones and the uploads

        def refuse(*args: object, **kwargs: object) -> None:
            raise AssertionError("a listing prepared a demonstration")

        monkeypatch.setattr(catalogue_module, "prepare_demonstration", refuse)
        first = svc.catalogue.listing()
        second = svc.catalogue.listing()  # parses the dropped ones again
        monkeypatch.undo()
        assert sorted(r.id for r, _ in first) == sorted(r.id for r in rows)
        assert [(r.id, r.name, i.kind, i.tool) for r, i in second] == [
            (r.id, r.name, i.kind, i.tool) for r, i in first
        ]
        assert len(svc.catalogue._demos) == 2
        assert len(svc.catalogue._identities) == 2
        oldest = first[0][0]  # dropped from the cache by the later ones
        assert svc.catalogue._demos.get(oldest.id) is None
        again = svc.get_demonstration(oldest.id)  # parsed again from the stored texts
        assert again.name == oldest.name
        assert again.demonstration.recording.n_rows == oldest.demonstration.recording.n_rows
    finally:
        svc.close()


def test_lru_cache_bounds() -> None:
    cache: LruCache[int, str] = LruCache(2)
    cache.put(1, "a")
    cache.put(2, "b")
    cache.get(1)
    cache.put(3, "c")
    assert (cache.get(1), cache.get(2), cache.get(3)) == ("a", None, "c")
    cache.drop(lambda k: k == 1)
    assert len(cache) == 1
    cache.discard(3)
    cache.discard(4)  # absent: nothing to do
    assert len(cache) == 0
    with pytest.raises(ValueError):
        LruCache(0)


def test_names_are_compared_in_nfc(service: PlanningService) -> None:
    from app.errors import Conflict

    service.catalogue.add(_upload("caf\u00e9"))  # é as one code point
    with pytest.raises(Conflict):
        service.catalogue.add(_upload("cafe\u0301"))  # e + combining acute accent

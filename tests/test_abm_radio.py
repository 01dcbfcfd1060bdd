"""Radio medium: range, next-step delivery, order, self, budget, neighbour search."""

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest

from abm.engine.radio import (
    BYTES_PER_STEP,
    RADIO_RANGE_M,
    RadioFaults,
    RadioMedium,
    brute_force_neighbours,
    message_bytes,
)
from abm.errors import AbmError


@dataclass(frozen=True)
class Msg:
    sender: int
    state: str = "FREE"
    note: str = ""


def _report_frames(pos, fwd):
    """The simulation's two direction callbacks for agents at ``pos`` facing ``fwd``:
    ``directions`` (vectorised) and ``frames`` (the small path's cos, sin)."""
    from physics.radio_geometry import report_directions

    def batch(rids, pts):
        return report_directions(pos[rids], fwd[rids], pts)

    def frame(rid):
        return float(np.cos(fwd[rid])), float(np.sin(fwd[rid]))

    return batch, frame


def ahead(rid, pts):
    """Fake direction: unit vectors in the world frame, z = -x (just a deterministic map)."""
    out = np.zeros((len(pts), 3))
    out[:, 2] = -1.0
    return out


def medium(**kw):
    return RadioMedium(np.random.default_rng(0), **kw)


def test_budget_is_230_bytes():
    assert BYTES_PER_STEP == 230
    assert message_bytes(Msg(3)) < 64


def test_range_is_sphere_of_040():
    pos = np.array([[0.0, 0.0], [0.399, 0.0], [0.0, -0.401], [0.2, 0.2]])
    radio = medium()
    radio.send(0, Msg(0))
    inbox = radio.route(pos, [0, 1, 2, 3], ahead)
    assert sorted(inbox) == [1, 3]
    assert inbox[1][0].distance == pytest.approx(0.399)
    assert RADIO_RANGE_M == 0.40


def test_never_to_sender_and_only_next_route():
    pos = np.zeros((2, 2))
    radio = medium()
    radio.send(0, Msg(0))
    first = radio.route(pos, [0, 1], ahead)
    assert list(first) == [1]
    assert radio.route(pos, [0, 1], ahead) == {}  # delivered once, at the next step only


def test_order_by_sender_then_emission():
    pos = np.zeros((4, 2))
    radio = medium()
    radio.send(2, Msg(2, note="a"))
    radio.send(1, Msg(1, note="b"))
    radio.send(2, Msg(2, note="c"))
    radio.set_beacon(3, Msg(3, note="beacon"))
    got = [r.message.note for r in radio.route(pos, [0], ahead)[0]]
    assert got == ["b", "a", "c", "beacon"]


def test_beacon_repeats_each_step_until_cleared():
    pos = np.zeros((2, 2))
    radio = medium()
    radio.set_beacon(1, Msg(1))
    for _ in range(3):
        assert len(radio.route(pos, [0], ahead)[0]) == 1
    radio.set_beacon(1, None)
    assert radio.route(pos, [0], ahead) == {}


def test_byte_budget_defers_overflow_to_next_steps():
    pos = np.zeros((2, 2))
    radio = medium()
    big = Msg(0, note="x" * 100)
    size = message_bytes(big)
    per_step = BYTES_PER_STEP // size
    for _ in range(5):
        radio.send(0, big)
    counts = []
    for _ in range(6):
        counts.append(len(radio.route(pos, [1], ahead).get(1, [])))
    assert counts[0] == per_step and sum(counts) == 5
    radio.send(0, Msg(0, note="y" * 300))  # can never fit in one step: dropped
    assert radio.route(pos, [1], ahead) == {}
    assert radio.dropped_budget == 1


@pytest.mark.parametrize(("dense", "grid"), [(0, 16), (0, 0), (10**9, 16)])
def test_neighbour_search_matches_brute_force(monkeypatch, dense, grid):
    import abm.engine.radio

    monkeypatch.setattr(abm.engine.radio, "DENSE_PAIRS", dense)  # grid or k-d, or dense
    monkeypatch.setattr(abm.engine.radio, "GRID_CELLS_PER_AGENT", grid)  # 0: k-d trees
    rng = np.random.default_rng(4)
    pos = rng.uniform(-3, 3, (600, 2))
    senders = sorted(rng.choice(600, 300, replace=False).tolist())
    radio = medium()
    for s in senders:
        radio.send(s, Msg(s))
    receivers = list(range(600))
    inbox = radio.route(pos, receivers, ahead)
    for r in receivers:
        expect = [senders[i] for i in brute_force_neighbours(pos, senders, r) if senders[i] != r]
        assert [x.message.sender for x in inbox.get(r, [])] == expect


def test_grid_pairs_are_the_dense_matrix_pairs_exactly():
    """The grid kernel keeps exactly the pairs of the dense test ``dx^2 + dy^2 <= r^2``
    (senders on receivers, at exactly the range, receivers far outside), in order."""
    from abm.engine.radio_pairs import pairs_in_range

    rng = np.random.default_rng(11)
    r = RADIO_RANGE_M
    for trial in range(60):
        m, k = int(rng.integers(0, 120)), int(rng.integers(0, 120))
        half = rng.uniform(0.05, 3.0)
        recv, send = rng.uniform(-half, half, (m, 2)), rng.uniform(-half, half, (k, 2))
        if m and k:
            send[: min(m, k) // 2] = recv[: min(m, k) // 2]  # co-located agents
            send[-1] = recv[0] + [r, 0.0]  # exactly in range
        if m > 1:
            recv[-1] = [50.0, -50.0]  # far from every sender
        d = recv[:, None, :] - send[None, :, :]
        want = np.nonzero(d[..., 0] ** 2 + d[..., 1] ** 2 <= r * r)
        got = pairs_in_range(recv, send, r, r * r)
        assert got[0].dtype == np.int64, trial
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1]), trial


def test_packet_loss_and_noise_from_generator():
    pos = np.zeros((201, 2))
    radio = RadioMedium(np.random.default_rng(1), RadioFaults(packet_loss=0.5, direction_noise=0.1))
    for s in range(1, 201):
        radio.send(s, Msg(s))
    got = radio.route(pos, [0], ahead)[0]
    assert 70 < len(got) < 130 and radio.lost == 200 - len(got)
    d = np.array([g.direction for g in got])
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert not np.allclose(d[:, 2], -1.0)


def test_same_seed_same_losses():
    def run():
        pos = np.zeros((50, 2))
        radio = RadioMedium(np.random.default_rng(7), RadioFaults(packet_loss=0.3))
        for s in range(1, 50):
            radio.send(s, Msg(s))
        return [g.message.sender for g in radio.route(pos, [0], ahead)[0]]

    assert run() == run()


@pytest.mark.parametrize("kw", [{"packet_loss": 1.5}, {"direction_noise": -1.0}])
def test_bad_faults(kw):
    with pytest.raises(AbmError):
        RadioFaults(**kw)


def test_report_messages_use_their_encoded_size():
    from abm.controllers.messages import Message, encode

    m = Message(0, "robot", "SEARCH_FOR_PIECE", "0", -1)
    assert message_bytes(m) == len(encode(m)) < BYTES_PER_STEP


def test_batch_directions_equal_per_receiver():
    rng = np.random.default_rng(2)
    pos = rng.uniform(-1, 1, (80, 2))

    def per(rid, pts):
        d = pts - pos[rid]
        n = np.hypot(*d.T)[:, None]
        return np.c_[d[:, :1], np.zeros(len(d)), d[:, 1:]] / n

    def batch(rids, pts):
        d = pts - pos[rids]
        n = np.hypot(*d.T)[:, None]
        return np.c_[d[:, :1], np.zeros(len(d)), d[:, 1:]] / n

    def run(**kw):
        radio = medium()
        for s in range(0, 80, 2):
            radio.send(s, Msg(s))
        box = radio.route(pos, list(range(80)), **kw)
        return {k: [(m.message.sender, m.direction, m.distance) for m in v] for k, v in box.items()}

    assert run(direction=per) == run(directions=batch)


@pytest.mark.parametrize(
    "faults", [RadioFaults(), RadioFaults(packet_loss=0.3, direction_noise=0.05)]
)
def test_small_python_path_equals_numpy_path(faults):
    rng = np.random.default_rng(9)
    pos = rng.uniform(-0.4, 0.4, (12, 2))
    fwd = rng.uniform(-3, 3, 12)

    batch, frame = _report_frames(pos, fwd)

    def run(**kw):
        radio = RadioMedium(np.random.default_rng(3), faults)
        for s in (0, 2, 3, 7, 11):
            radio.send(s, Msg(s))
        radio.set_beacon(5, Msg(5))
        box = radio.route(pos, list(range(12)), **kw)
        return radio.lost, {
            k: [(m.message.sender, m.direction, m.distance) for m in v] for k, v in box.items()
        }

    lost_a, a = run(directions=batch)
    lost_b, b = run(directions=batch, frames=frame)
    assert lost_a == lost_b and a.keys() == b.keys()
    for k in a:
        assert [x[0] for x in a[k]] == [x[0] for x in b[k]]
        np.testing.assert_allclose([x[1] for x in a[k]], [x[1] for x in b[k]], atol=1e-12)
        np.testing.assert_allclose([x[2] for x in a[k]], [x[2] for x in b[k]], atol=1e-15)


def test_message_bound_covers_the_largest_report_messages():
    from abm.controllers.messages import Message
    from abm.engine.simulation import message_bound
    from reactions.plan import report_plan

    bound = message_bound(report_plan())
    biggest = Message(9999, "piece", "PIECE_8", "2", 42, "7", 1.5, "8", 3, 7, True, 3)
    assert message_bytes(biggest) <= bound <= BYTES_PER_STEP


def test_frozen_builder_builds_equal_frozen_objects():
    """The cheaper builder gives objects equal to the class's own (type, fields, hash)."""
    from abm.engine.radio import Delivery
    from abm.engine.tuning import frozen_builder

    build = frozen_builder(Delivery)
    got, ref = build("m", (0.0, 0.0, -1.0), 0.25), Delivery("m", (0.0, 0.0, -1.0), 0.25)
    assert type(got) is Delivery and got == ref and hash(got) == hash(ref)
    assert repr(got) == repr(ref)
    ir = np.arange(9.0)

    @dataclass(frozen=True)
    class Wide:
        step: int
        ir: np.ndarray
        locked: bool
        inbox: tuple = ()

    wide = frozen_builder(Wide)(3, ir, True, (ref,))
    assert wide == Wide(3, ir, True, (ref,)) and wide.ir is ir
    with pytest.raises(dataclasses.FrozenInstanceError):
        wide.step = 8
    assert frozen_builder(tuple) is tuple


@pytest.mark.parametrize("small", [False, True])
def test_received_packets_are_the_named_tuples_the_constructor_gives(small):
    """Both routing paths build ``Received`` in bulk (``tuple.__new__``): the same
    objects as ``Received(message, direction, distance)``, immutable, by name."""
    from abm.controllers.io import Received
    from abm.engine.radio import Delivery
    pos = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.2]])
    fwd = np.array([0.0, 1.0, -2.0])

    batch, frame = _report_frames(pos, fwd)

    extra = {"frames": frame} if small else {}
    packets = [Msg(sender) for sender in range(3)]
    inboxes = []
    for make in (Received, Delivery):
        radio = RadioMedium(np.random.default_rng(0), make_received=make)
        for sender in range(3):
            radio.send(sender, packets[sender])
        inboxes.append(radio.route(pos, [0, 1, 2], directions=batch, **extra))
    fast, reference = inboxes
    assert fast.keys() == reference.keys() == {0, 1, 2}
    for rid, box in fast.items():
        assert [type(r) for r in box] == [Received] * len(box)
        ref = [Received(d.message, d.direction, d.distance) for d in reference[rid]]
        assert list(box) == ref and [hash(r) for r in box] == [hash(r) for r in ref]
        assert box[0].message is reference[rid][0].message
    with pytest.raises(AttributeError):
        fast[0][0].distance = 1.0


def test_frozen_builder_refuses_what_it_cannot_copy():
    """Classes with their own __init__ work, __post_init__ or unfrozen keep their constructor."""
    from abm.engine.tuning import frozen_builder

    @dataclasses.dataclass
    class Loose:
        a: int

    @dataclasses.dataclass(frozen=True)
    class Checked:
        a: int

        def __post_init__(self):
            pass

    @dataclasses.dataclass(frozen=True)
    class Hidden:
        a: int
        b: int = dataclasses.field(default=0, init=False)

    for cls in (Loose, Checked, Hidden):
        assert frozen_builder(cls) is cls


UNREAD_FAULTS = [
    RadioFaults(packet_loss=0.2, direction_noise=0.05),
    RadioFaults(packet_loss=0.2),  # no noise: unread packets are dropped before their geometry
    RadioFaults(),
]


def _route_kwargs(mode, batch, frame):
    """How a test routes: vectorised directions, the small path, or one receiver at a time."""
    if mode == "one_by_one":
        return {"direction": lambda rid, pts: batch(np.full(len(pts), rid), pts)}
    return {"directions": batch, **({"frames": frame} if mode == "small" else {})}


ROUTE_MODES = ["batch", "small", "one_by_one"]


@pytest.mark.parametrize("faults", UNREAD_FAULTS)
@pytest.mark.parametrize("mode", ROUTE_MODES)
def test_pieces_get_robot_packets_only_with_the_same_draws(mode, faults):
    """robot_only_from=R: packets between two agents >= R are not handed over; the
    loss and noise draws (and so every other delivery) are those of the unfiltered run."""
    rng = np.random.default_rng(4)
    pos = rng.uniform(-0.3, 0.3, (10, 2))
    fwd = rng.uniform(-3, 3, 10)

    batch, frame = _report_frames(pos, fwd)

    def run(**kw):
        radio = RadioMedium(np.random.default_rng(5), faults, **kw)
        for s in (0, 1, 4, 6, 8):  # robots 0..3, pieces 4..9
            radio.send(s, Msg(s))
        radio.set_beacon(9, Msg(9))
        box = radio.route(pos, list(range(10)), **_route_kwargs(mode, batch, frame))
        return radio, {k: [(m.message.sender, m.direction) for m in v] for k, v in box.items()}

    full_radio, full = run()
    deaf_radio, deaf = run(robot_only_from=4)
    expected = {
        k: [x for x in v if k < 4 or x[0] < 4] for k, v in full.items()
    }
    expected = {k: v for k, v in expected.items() if v}
    assert deaf == expected
    assert any(k >= 4 and any(x[0] >= 4 for x in v) for k, v in full.items())  # some were cut
    assert deaf_radio.lost == full_radio.lost
    assert deaf_radio.rng.random() == full_radio.rng.random()  # same draws consumed


@pytest.mark.parametrize("faults", UNREAD_FAULTS)
@pytest.mark.parametrize("mode", ROUTE_MODES)
def test_silent_receivers_get_nothing_and_leave_every_draw(mode, faults):
    """``silent`` receivers' packets are drawn for but not built: every other inbox
    is the one of the run where they listen (with and without loss and noise)."""
    rng = np.random.default_rng(8)
    pos = rng.uniform(-0.3, 0.3, (9, 2))
    fwd = rng.uniform(-3, 3, 9)

    batch, frame = _report_frames(pos, fwd)

    def run(silent):
        radio = RadioMedium(np.random.default_rng(2), faults)
        for s in range(9):
            radio.send(s, Msg(s))
        box = radio.route(pos, list(range(9)), silent=silent, **_route_kwargs(mode, batch, frame))
        return radio.lost, {k: [(m.message.sender, m.direction) for m in v] for k, v in box.items()}

    lost, listening = run(())
    lost_silent, quiet = run({2, 5})
    assert lost == lost_silent and {2, 5} & listening.keys() == {2, 5}
    assert quiet == {k: v for k, v in listening.items() if k not in (2, 5)}

"""PIL and HIL: the wire protocol, the firmware in closed loop under QEMU, faults on the link, record -> identify.

The QEMU runs need arm-none-eabi-gcc and qemu-system-arm: the ``toolchain`` fixture of
test_embedded.py installs them with apt-get when root (else skips, or fails under CI).
The HIL path is the real one: the firmware's UART on QEMU's ``-serial pty``, opened by
pyserial as it opens a board's USB serial device.
"""

from __future__ import annotations

import binascii
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aiactl import PI
from aiactl.cli.main import main as cli_main
from aiactl.link import (DRIVE, OUTPUT, SAMPLE, Link, LinkError, Message, bytes_per_sample, decode, encode,
                         real_to_wire, wire_to_real, FMT_Q16, FMT_F32)
from aiactl.pneumatic import pneumatic_plant
from aiactl.references import Step
from aiactl.sensor import Sensor
from aiactl import pil

from test_embedded import toolchain  # noqa: F401  (the fixture that installs the tools)

ROOT = Path(__file__).resolve().parents[1]
POS_PI = ROOT / "experiments" / "physics-tuned" / "positioning_pi.toml"


# ------------------------------------------------------------------ protocol (no QEMU)

def _cobs_decode(data: bytes) -> bytes:
    """COBS decoding written from the definition (Cheshire and Baker 1999), independent of the C code."""
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        out += data[i + 1:i + code]
        i += code
        if code < 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


@pytest.mark.parametrize("msg", [Message(SAMPLE, 0, 0, (0, 0)), Message(SAMPLE, 0, 7, (65536, -131072)),
                                 Message(OUTPUT, 0, 2 ** 32 - 1, (-1, 0, 2 ** 31 - 1, -2 ** 31, 5, 0)),
                                 Message(DRIVE, 0, 123456, (0x00FF00FF,))])
def test_frame_layout_crc_and_cobs_against_independent_code(msg: Message) -> None:
    frame = encode(msg)
    assert frame[-1] == 0 and 0 not in frame[:-1]
    payload = _cobs_decode(frame[:-1])
    n = len(msg.values)
    assert len(payload) == 9 + 4 * n
    assert payload[0] == 1 and payload[1] == msg.type and payload[2] == msg.code
    assert int.from_bytes(payload[3:7], "little") == msg.seq
    vals = [int.from_bytes(payload[7 + 4 * j:11 + 4 * j], "little", signed=True) for j in range(n)]
    assert tuple(vals) == msg.values
    # CRC-16/CCITT-FALSE: binascii.crc_hqx with init 0xFFFF is the same CRC
    assert int.from_bytes(payload[-2:], "little") == binascii.crc_hqx(payload[:-2], 0xFFFF)
    assert decode(frame[:-1]) == msg


def test_every_single_byte_error_is_refused() -> None:
    frame = bytearray(encode(Message(OUTPUT, 0, 41, (1, 2, 3, -4, 5, 6))))[:-1]
    for i in range(len(frame)):
        for bit in (0x01, 0x80):
            bad = bytearray(frame)
            bad[i] ^= bit
            with pytest.raises(LinkError) as ei:
                decode(bytes(bad))
            assert ei.value.kind == "frame"
    for cut in range(1, len(frame)):  # a truncated frame
        with pytest.raises(LinkError, match="refused"):
            decode(bytes(frame[:cut]))


def test_bytes_per_sample_fit_921600_baud_at_1khz() -> None:
    to_t, from_t = bytes_per_sample()
    assert (to_t, from_t) == (19, 35)
    assert max(to_t, from_t) * 10 * 1000 < 921600


def test_wire_values() -> None:
    assert real_to_wire(1.5, FMT_Q16) == 98304 and wire_to_real(98304, FMT_Q16) == 1.5
    assert wire_to_real(real_to_wire(0.1, FMT_F32), FMT_F32) == float(np.float32(0.1))


# ------------------------------------------------------------------ QEMU

@pytest.fixture(scope="module")
def pi_ctrl():
    from aiactl._toml import read_toml
    from aiactl.controllers import controller_from_toml
    return controller_from_toml(read_toml(POS_PI)["controller"], str(POS_PI))


@pytest.fixture(scope="module")
def fw_m0_fixed(toolchain, pi_ctrl, tmp_path_factory):  # noqa: F811
    return pil.build_firmware(pi_ctrl, 0.001, "m0", fixed=True, build_dir=tmp_path_factory.mktemp("m0fx"))


def test_hil_on_qemu_pty_10s_at_1khz_bit_for_bit(fw_m0_fixed, tmp_path, capsys) -> None:
    """`aiactl hil --port <QEMU's pty>`: 10 s at 1 kHz on the physics plant, fixed point, 0 difference."""
    with pil.boot(fw_m0_fixed) as q:
        rc = cli_main(["hil", "--port", q.pty, str(POS_PI), "--out", str(tmp_path / "hil"), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0, doc
    assert doc["samples"] == doc["samples_planned"] == 10001
    assert doc["target"] == "m0" and doc["error"] is None and doc["stopped_safe"]
    c = doc["comparison"]
    assert c["ok"] and c["max_abs_du"] == 0 and c["max_abs_dy"] == 0 and c["samples"] == 10001
    assert doc["metrics"]["target"] == doc["metrics"]["host"]
    assert 0 < doc["stack_bytes_max"] < 2048
    steps = np.genfromtxt(tmp_path / "hil" / "steps.csv", delimiter=",", names=True)
    assert steps.size == 10001 and np.array_equal(steps["u"], steps["u_host"])
    # valve duties: inlet for u > 0, exhaust for u < 0, 0.01 % units
    u = steps["u"]
    assert np.all((steps["inlet"] > 0) == (u > 0)) and np.all((steps["exhaust"] > 0) == (u < 0))
    assert np.all(np.abs(steps["inlet"] - steps["exhaust"] - np.clip(u, -100, 100) * 100) <= 1)


def _faulty_run(q: pil.Qemu, ctrl, inject) -> pil.LoopResult:
    with Link(q.pty, timeout=0.5) as link:
        inject(link)
        return pil.run_loop(link, pneumatic_plant(), ctrl, Step(final=60.0, initial=20.0), 0.4, 0.001,
                            sensor=Sensor(quantum=0.01))


@pytest.mark.parametrize("fault", ["bad_frame", "lost", "repeated", "timeout"])
def test_faults_on_the_link_stop_safe_and_keep_what_was_received(fw_m0_fixed, pi_ctrl, fault) -> None:
    K = 150

    def inject(link: Link) -> None:
        def tx(msg: Message, frame: bytes) -> bytes:
            if msg.type != SAMPLE or msg.seq != K:
                return frame
            if fault == "bad_frame":
                b = bytearray(frame)
                b[5] ^= 0x10
                return bytes(b)
            if fault == "lost":
                return encode(Message(SAMPLE, 0, K + 1, msg.values))
            if fault == "repeated":
                return encode(Message(SAMPLE, 0, K - 1, msg.values))
            return frame
        link.tx_filter = tx
        if fault == "timeout":  # the target's answer to sample K never arrives
            link.rx_filter = lambda frame: decode(frame).seq != K or decode(frame).type != OUTPUT
    with pil.boot(fw_m0_fixed) as q:
        res = _faulty_run(q, pi_ctrl, inject)
        # the target is still there and safe: a new run starts from a reset
        with Link(q.pty, timeout=2.0) as link:
            ok = pil.run_loop(link, pneumatic_plant(), pi_ctrl, Step(final=60.0, initial=20.0), 0.05, 0.001)
    kind = {"bad_frame": "frame", "lost": "lost", "repeated": "repeated", "timeout": "timeout"}[fault]
    assert res.error is not None and res.error.kind == kind, res.error
    assert "stopped safe" in str(res.error) or kind == "timeout"
    assert res.n_done == K
    assert res.stack_bytes is not None  # STOPPED received: valves closed
    assert np.all(np.isfinite(res.response.u[:K])) and np.all(np.isnan(res.response.u[K:]))
    assert res.response.summary["diverged_at"] == K
    host = pil.compare(res, pneumatic_plant(), pi_ctrl, Step(final=60.0, initial=20.0), 0.4, 0.001,
                       sensor=Sensor(quantum=0.01), fixed=True)
    assert host["max_abs_du"] == 0 and host["samples"] == K
    assert ok.error is None and ok.n_done == 51


def test_port_gone_is_a_clear_error_with_the_samples_kept(fw_m0_fixed, pi_ctrl) -> None:
    with pil.boot(fw_m0_fixed) as q:
        def unplug(k: int, link: Link) -> None:
            if k == 80:
                q.close()
        with Link(q.pty, timeout=1.0) as link:
            res = pil.run_loop(link, pneumatic_plant(), pi_ctrl, Step(final=60.0, initial=20.0), 0.3, 0.001,
                               on_sample=unplug)
    assert res.error is not None and res.error.kind in ("port", "timeout"), res.error
    assert res.n_done == 80 and np.all(np.isfinite(res.response.y[:80]))


def test_pil_cli_float_m3_recommended_pid(toolchain, tmp_path, capsys) -> None:  # noqa: F811
    """`aiactl pil experiments/recommended/controller.toml --target m3`: the float recommended controller, bit for bit on replay."""
    rc = cli_main(["pil", str(ROOT / "experiments" / "recommended" / "controller.toml"), "--target", "m3",
                   "--t-end", "0.5", "--json", "--out", str(tmp_path / "p")])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0, doc
    c = doc["comparison"]
    assert c["replay_ulp_u"] == 0 and c["ok"]
    assert c["max_abs_dy"] < 0.05  # float target against the double host (u: reported, see docs/link.md)
    ins = doc["instructions_per_step"]
    assert 500 < ins["mean"] <= ins["max"] < 20000
    assert 102 <= ins["calibration_insns"] <= 106  # the SysTick clock assumed is QEMU's
    f = doc["firmware"]
    assert f["runtime_flash"] <= 2048 and f["runtime_ram"] <= 512
    assert (tmp_path / "p" / "firmware.elf").is_file() and (tmp_path / "p" / "pil.json").is_file()


def test_record_then_identify(toolchain, tmp_path, capsys) -> None:  # noqa: F811
    """record a valve step on the PIL target (fixed point, m0) with the paper's plant, identify it."""
    out = tmp_path / "rec"
    rc = cli_main(["record", "--target", "m0", "--fixed", "--plant", "ipa-paper", "--type", "pi", "--kp", "1",
                   "--u-min", "-100", "--u-max", "100",
                   "--dt", "0.01", "--t-end", "3", "--amplitude", "10", "--out", str(out)])
    capsys.readouterr()
    assert rc == 0
    text = (out / "recording.csv").read_text()
    assert "# excitation: step" in text
    assert "# position_from: the host's plant model" in text  # the QEMU ports have no encoder
    rows = [ln for ln in text.splitlines() if not ln.startswith("#")]
    assert rows[0] == "t,u,y"
    data = np.genfromtxt(rows, delimiter=",", names=True)
    assert data.size == 301 and np.all(data["u"][data["t"] >= 0.1 + 1e-9] == 10.0)
    res = subprocess.run([sys.executable, "-m", "aiactl", "identify", str(out / "recording.csv"), "--poles", "3", "--zeros", "2", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    # the paper's plant, whose DC gain is 0.6925 / 0.2154, identified from what the target drove
    assert doc["fit_val"] > 99.0
    assert doc["dc_gain"] == pytest.approx(0.6925 / 0.2154, rel=1e-3)


def test_a_port_that_cannot_be_opened_is_bad_input(capsys) -> None:
    rc = cli_main(["hil", "--port", "/dev/aiactl-no-such-port", str(POS_PI)])
    err = capsys.readouterr().err
    assert rc == 2 and "--port /dev/aiactl-no-such-port" in err and "Traceback" not in err

#!/usr/bin/env bash
# The whole chain against the PIL target: rig -> record -> identify -> tune -> export -> PIL.
#
#   examples/rig_to_pil/run.sh [OUT]        (default OUT: build/rig_to_pil)
#
# The "rig" is the paper's plant (ipa-paper) standing in for the cylinder, driven by the
# fixed-point firmware on an emulated Cortex-M0 (QEMU microbit) over the wire protocol.
# On a real rig, give `record` and the final check `--port /dev/ttyACM0` (aiactl hil) instead
# of the PIL target.  Needs arm-none-eabi-gcc and qemu-system-arm (docs/link.md).
set -euo pipefail
out="${1:-build/rig_to_pil}"
aiactl="${AIACTL:-aiactl}"
rm -rf "$out"
mkdir -p "$out"
lim=(--u-min -100 --u-max 100 --antiwindup conditional)

# 1. record: a PRBS of the valve command (open loop) at 100 Hz, 12 s
"$aiactl" record --target m0 --fixed --plant ipa-paper --type pi --kp 1 "${lim[@]}" --dt 0.01 --t-end 12 \
    --excitation prbs --amplitude 10 --prbs-period 0.4 --out "$out/record"
# 2. identify the transfer function from the recording
"$aiactl" identify "$out/record/recording.csv" --poles 3 --zeros 2 --out "$out/identify"
# 3. tune a PI on the identified model (PSO, ITAE, 10 mm step)
"$aiactl" tune --plant "$out/identify/model.toml" --type pi "${lim[@]}" --step 10 --t-end 10 --dt 0.01 \
    --objective itae --particles 12 --iterations 15 --seed 1 --no-plots --out "$out/tune"
# 4. export the tuned controller for the firmware (float and fixed-point initialisers)
"$aiactl" export --config "$out/tune/best.toml" --fixed --out "$out/aiactl_params.h"
# 5. PIL: the tuned controller as fixed-point firmware on the Cortex-M0, against the rig's plant
"$aiactl" pil "$out/tune/best.toml" --plant ipa-paper --target m0 --fixed --out "$out/pil"

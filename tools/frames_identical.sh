#!/usr/bin/env bash
# Proves two builds draw the same frames: frames 0..100 of each scene through `export`, and
# frame 1,000,000 through `play --epoch` (frame 0 pinned in the past, so frame 10^6 falls a
# few seconds after start), compared byte for byte between binary A and binary B.
#
# Usage: tools/frames_identical.sh BIN_A BIN_B [SCENE_DIR...]
#   (default scenes: scenes/demo scenes/garden scenes/chelsea; run from the repository root)
# Each binary works on its own copy of each scene folder, so each prepares and fits with its
# own code (a model file one of them wrote is never read by the other).
# FRAMES_IDENTICAL_LEAD (seconds, default 20) is how long after start frame 10^6 is due: raise
# it on a host so loaded that a scene takes longer than that to prepare (a missing frame fails).
# Prints every comparison; exits 1 on any difference or missing frame, 2 on bad usage.
set -u

if [ $# -lt 2 ]; then
    echo "usage: $0 BIN_A BIN_B [SCENE_DIR...]" >&2
    exit 2
fi
bin_a=$1
bin_b=$2
shift 2
scenes=("$@")
[ ${#scenes[@]} -eq 0 ] && scenes=(scenes/demo scenes/garden scenes/chelsea)
for bin in "$bin_a" "$bin_b"; do
    [ -x "$bin" ] || { echo "$bin: not an executable" >&2; exit 2; }
done

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# Frame 10^6 is due LEAD seconds after the player starts: time enough to prepare the scene.
lead=${FRAMES_IDENTICAL_LEAD:-20}
far=1000000
failures=0

# compare NAME FILE_A FILE_B: one line saying whether two frames are byte-identical.
compare() {
    if [ ! -f "$2" ] || [ ! -f "$3" ]; then
        echo "MISSING $1 (a: $([ -f "$2" ] && echo ok || echo absent), b: $([ -f "$3" ] && echo ok || echo absent))"
        failures=$((failures + 1))
    elif cmp -s "$2" "$3"; then
        echo "same    $1 ($(sha256sum < "$2" | cut -c1-16))"
    else
        echo "DIFFER  $1"
        failures=$((failures + 1))
    fi
}

for scene_dir in "${scenes[@]}"; do
    name=$(basename "$scene_dir")
    for side in a b; do
        mkdir -p "$work/$side"
        cp -r "$scene_dir" "$work/$side/$name"
        rm -f "$work/$side/$name"/*.model
    done
    fps=$(sed -n 's/^fps *= *\([0-9]*\).*/\1/p' "$scene_dir/scene.toml" | head -n 1)
    fps=${fps:-30}
    # Frames 0..100 through export (101 frames: seconds = 101 / fps).
    seconds=$(awk -v f="$fps" 'BEGIN { printf "%.6f", 101 / f }')
    for side in a b; do
        bin=$bin_a
        [ $side = b ] && bin=$bin_b
        if ! "$bin" export "$work/$side/$name/scene.toml" --seconds "$seconds" \
            -o "$work/$side/$name-export" > "$work/$side/$name-export.log" 2>&1; then
            echo "export of $name failed with $bin:"
            tail -n 5 "$work/$side/$name-export.log"
            failures=$((failures + 1))
        fi
    done
    count=$(ls "$work/a/$name-export" 2> /dev/null | wc -l)
    echo "$name: export frames 0..100 ($count files each)"
    for n in 0 100; do
        f=$(printf 'frame-%08d.png' $n)
        compare "$name export frame $n" "$work/a/$name-export/$f" "$work/b/$name-export/$f"
    done
    # The frames between: each difference is reported (0 and 100 were above).
    same=0
    for f in $(ls "$work/a/$name-export" 2> /dev/null); do
        if cmp -s "$work/a/$name-export/$f" "$work/b/$name-export/$f"; then
            same=$((same + 1))
        elif [ "$f" != frame-00000000.png ] && [ "$f" != frame-00000100.png ]; then
            compare "$name export $f" "$work/a/$name-export/$f" "$work/b/$name-export/$f"
        fi
    done
    echo "        $name export: $same of $count frames byte-identical"
    # Frame 10^6 through play: frame 0 pinned so that frame 10^6 is due `lead` seconds on.
    # A loaded host can make a run miss it (still preparing, or the frame skipped as late):
    # such a run is tried again with a longer lead, three times at most.
    f=$(printf 'frame-%08d.png' $far)
    for side in a b; do
        bin=$bin_a
        [ $side = b ] && bin=$bin_b
        for try in 1 2 3; do
            wait_s=$((lead * try))
            now=$(date +%s)
            epoch=$((now + wait_s - far / fps))
            frames=$(((wait_s + 3) * fps))
            rm -rf "$work/$side/$name-play"
            "$bin" play "$work/$side/$name/scene.toml" --no-watch \
                --sink "png:$work/$side/$name-play" --epoch "$epoch" --frames "$frames" \
                > "$work/$side/$name-play.log" 2>&1
            [ -f "$work/$side/$name-play/$f" ] && break
            echo "        $name: $bin did not draw frame $far with a ${wait_s} s lead:"
            tail -n 3 "$work/$side/$name-play.log" | sed 's/^/        /'
        done
    done
    compare "$name play frame $far" "$work/a/$name-play/$f" "$work/b/$name-play/$f"
done

if [ $failures -gt 0 ]; then
    echo "$failures difference(s) or missing frame(s) between $bin_a and $bin_b"
    exit 1
fi
echo "all frames compared are byte-identical between $bin_a and $bin_b"

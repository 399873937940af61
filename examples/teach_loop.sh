#!/usr/bin/env bash
# The whole kinteach loop on the shipped robot and demos, as a shell pipeline:
#   learn a pick-and-place primitive from 5 demonstrations, run it on the simulated LWR under
#   Task Transition Control while a scripted teacher guides the end effector to a new goal,
#   refine the primitive from the run log, three times; then run the refined primitive alone
#   and print how far it lands from the teacher's goal after each step. Pictures and a video
#   of the last taught run go to OUT.
# Usage: bash examples/teach_loop.sh [OUT]   (default OUT: out/teach_loop)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-out/teach_loop}"
mkdir -p "$out"
demos=("$root"/demos/pick/demo_0[0-4].csv)
teach="$root/teach/shift_goal.toml"   # a template: the offset is filled in per run
goal="-0.5,0.006,0.027"          # where the teacher wants the goal (seed 000 V-A)
eta="${ETA:-0.8}"

echo "== learn: 7 states from ${#demos[@]} demos" >&2
kinteach learn "${demos[@]}" --states 7 -o "$out/pick.r1.json" --force
kinteach generate "$out/pick.r1.json" -o "$out/pick.r1.csv" --force
kinteach plot "$out/pick.r1.json" "${demos[@]}" -o "$out/pick.r1.png" --force

for i in 1 2 3; do
  echo "== teach $i: TTC run; from 3 s a hand pushes the motion toward [$goal] by what is" \
       "still missing and holds until the end; then refine (eta $eta)" >&2
  # the teacher's hand: a spring toward the reference shifted by (goal - current goal)
  kinteach show "$out/pick.r$i.json" --json | python3 -c '
import json, sys
goal = [float(v) for v in sys.argv[1].split(",")]
now = json.load(sys.stdin)["state_table"][-1]["mean"]
off = ", ".join(f"{g - n:.4f}" for g, n in zip(goal, now))
print(open(sys.argv[2]).read().replace("offset = [0.0, 0.0, 0.0]", f"offset = [{off}]"))
' "$goal" "$teach" > "$out/teach$i.toml"
  kinteach run --robot lwr4 --primitive "$out/pick.r$i.json" --controller ttc \
      --teach-script "$out/teach$i.toml" -o "$out/teach$i.mcap" --json --force > "$out/teach$i.json"
  kinteach refine "$out/pick.r$i.json" "$out/teach$i.mcap" --eta "$eta" \
      -o "$out/pick.r$((i + 1)).json" --force
done

echo "== autonomous run of the refined primitive" >&2
kinteach run --robot lwr4 --primitive "$out/pick.r4.json" --controller ttc \
    -o "$out/final.mcap" --json --force > "$out/final.json"
kinteach plot "$out"/pick.r{1,2,3,4}.json -o "$out/lineage.png" --force
kinteach plot "$out/final.mcap" -o "$out/final.png" --force
echo "== video of the last taught run (the teacher's hand as a red arrow)" >&2
kinteach render "$out/teach3.mcap" -o "$out/teach3.mp4" --force

python3 - "$out" "$goal" <<'PY'
import json, math, subprocess, sys
out, goal = sys.argv[1], [float(v) for v in sys.argv[2].split(",")]
def dist(p):
    return math.dist(p, goal) * 1000.0
print(f"what improved (distance of the goal from the teacher's [{sys.argv[2]}] m):")
for r in (1, 2, 3, 4):
    s = json.loads(subprocess.run(["kinteach", "show", f"{out}/pick.r{r}.json", "--json"],
                                  check=True, capture_output=True, text=True).stdout)
    print(f"  primitive revision {r}: learned goal {dist(s['state_table'][-1]['mean']):6.1f} mm")
for i in (1, 2, 3):
    final = json.load(open(f"{out}/teach{i}.json"))["frames"]["ee"]["final"]
    print(f"  taught run {i}: end effector ended {dist(final):6.1f} mm away")
final = json.load(open(f"{out}/final.json"))["frames"]["ee"]["final"]
print(f"  autonomous run of revision 4: end effector ended {dist(final):6.1f} mm away")
print(f"pictures: {out}/pick.r1.png {out}/lineage.png {out}/final.png; video: {out}/teach3.mp4")
PY

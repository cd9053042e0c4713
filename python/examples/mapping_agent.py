"""The agent that maps as it goes, from Python: a USA-Net map trained online from the robot's
own frames, language-driven frontier exploration, on houses of a split it never saw.

    python python/examples/mapping_agent.py --split test --seed 33100 --episodes 3

Prints success, SPL, episodes with a contact, the time per step and the map's quality at the
end of each episode (against the exact scene). The heavy work runs in Rust
(``usanet._native.rollout_mapping``, the same code as ``usanet rollout --policy mapping``).
"""

import argparse
import json

import usanet
from usanet import _native


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="LangNavHouses-v0")
    parser.add_argument("--split", default="test", help="train, val or test (houses envs)")
    parser.add_argument("--seed", type=int, default=33100)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument(
        "--config", default=None, help="a JSON file of usanet::agent::MappingAgentConfig"
    )
    args = parser.parse_args()
    config = open(args.config).read() if args.config else None
    report = json.loads(
        _native.rollout_mapping(
            str(usanet.spec_path(args.env)),
            episodes=args.episodes,
            seed=args.seed,
            split=args.split,
            config_json=config,
        )
    )
    r = report["rollout"]
    print(
        f"success {r['success']:.2f}  SPL {r['spl']:.3f}  "
        f"episodes with a contact {r['contact_episode_rate']:.2f}  "
        f"{report['ms_per_step']:.1f} ms/step"
    )
    for e in report["episodes"]:
        row, q = e["row"], e["quality"]
        print(
            f"  seed {row['seed']}: {row['goal_text']!r} -> {e['goal_labels']}, "
            f"success {row['success']}, {row['steps']} steps, {row['collisions']} contacts; "
            f"map: SDF error {q['sdf_error_m']:.3f} m, navigable IoU {q['navigable_iou']:.2f}, "
            f"semantic top-1 {q['semantic_top1']:.2f}, explored {q['explored_m2']:.0f} m^2"
        )


if __name__ == "__main__":
    main()

"""Evaluate a random policy on usanet/LangNav-v0: success rate and collisions.

Run with: python python/examples/evaluate_random.py
"""

import gymnasium as gym

import usanet  # noqa: F401  (registers the envs)

env = gym.make("usanet/LangNav-v0", width=64, height=64)
successes, collisions, steps = 0, 0, 0
for episode in range(5):
    obs, info = env.reset(seed=episode)
    print(f"episode {episode}: {info['goal_text']!r}, {info['geodesic_distance_m']:.2f} m away")
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        done = terminated or truncated
    successes += info["success"]
    collisions += info["collisions"]
    steps += info["episode_step"]
print(f"success {successes / 5:.2f}, collision rate {collisions / max(steps, 1):.3f}")
env.close()

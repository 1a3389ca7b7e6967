"""3D renders of one episode, headless: a PNG snapshot and an animated GIF.

    python -m smaddpg_trl.render scenario=deception [n_agents=6] [seed=0] [out=docs/img] [fps=8]
    python -m smaddpg_trl.render run_dir=<training run> [n_agents=K] [seed=0]    # a trained run's policies

UAVs fly with trails (the adversary red), landmarks are cubes (the goal gold), air obstacles translucent spheres
inside the wireframe of their critical zone. The episode is flown by `ScriptedPolicy`, or by ``run_dir``'s greedy
policies."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .cli import parse_kv, require, run_cli

AGENT_COLOURS = ["#1f77b4", "#2ca02c", "#9467bd", "#17becf", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22"]
LM_COLOURS = ["#d62728", "#2ca02c", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b"]


def snapshot(td, scenario) -> dict:
    """What `draw` reads of an env output (the lead group's UAVs as ``"lead"``), and its rates."""
    keys = {k: k for k in [("landmarks", "position"), ("landmarks", "mask"), ("obstacles", "position"),
                           ("obstacles", "mask"), ("adversary", "position"), ("landmarks", "is_goal"),
                           ("landmarks", "color")]}
    keys.update({("lead", k): (scenario.lead, k) for k in ("position", "mask")})
    g = {name: td[k].detach().cpu().numpy()[0] for name, k in keys.items() if k in td.keys(True)}
    g["step"] = int(td["step_count"][0, 0])
    g["rates"] = {"success": float(td["success"][0, 0])}
    g["rates"].update({k.label or k.name: float(td[k.name][0, 0]) for k in scenario.info_keys if k.rate})
    return g


def rollout_frames(scenario: str, n_agents: int, seed: int, run_dir: str = "", **overrides
                   ) -> tuple[list[dict], object, str]:
    """One episode flown by the scripted baseline or ``run_dir``'s greedy policies: (frames, env, who flew it)."""
    import torch
    from tensordict import TensorDict

    from .envs import make_env
    from .evaluate import ScriptedRunner
    from .policy import Policy
    from .scripted import ScriptedPolicy

    if run_dir:
        flyer, n, _ = Policy.load(Path(run_dir), 1, seed, n_agents)
        env, pilot = flyer.env, flyer.cfg.algo.name
        td = env.reset(TensorDict({"n_agents": torch.tensor([n])}, batch_size=[1]))
    else:
        n, pilot = n_agents or 6, "scripted"
        env = make_env(scenario, num_envs=1, n_agents=n, max_agents=n, seed=seed, **overrides)
        flyer, td = ScriptedRunner(ScriptedPolicy(env)), env.reset()
    frames, targets = [snapshot(td, env.scenario)], None
    with torch.no_grad():
        for t in range(env.cfg.max_steps):
            td, targets, _ = flyer.act(td, t, targets, explore=False)
            td = env.step(td)["next"]
            frames.append(snapshot(td, env.scenario))
    return frames, env, pilot


def _sphere(ax, c, r, wire: bool = False, **style):
    u, v = np.mgrid[0 : 2 * np.pi : 14j, 0 : np.pi : 8j]
    x, y, z = c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v)
    (ax.plot_wireframe if wire else ax.plot_surface)(x, y, z, **style)


def draw(ax, frames: list[dict], env, title: str) -> None:
    cfg, f = env.cfg, frames[-1]
    ax.clear()
    c, h = np.array(cfg.arena_center), np.array(cfg.arena_half_extent)
    ax.set(xlim=(c[0] - h[0], c[0] + h[0]), ylim=(c[1] - h[1], c[1] + h[1]), zlim=(c[2] - h[2], c[2] + h[2]),
           xlabel="x (m)", ylabel="y (m)", zlabel="altitude (m)")
    ax.set_box_aspect(tuple(h))
    for p, on in zip(f["obstacles", "position"], f["obstacles", "mask"]):
        if on:
            _sphere(ax, p, cfg.r_adv, color="#555555", alpha=0.35, linewidth=0, shade=True)
            _sphere(ax, p, cfg.r_adv + cfg.r_critic, wire=True, color="#999999", alpha=0.25, linewidth=0.4)
    goal, colours = f.get(("landmarks", "is_goal")), f.get(("landmarks", "color"))
    for j, (p, on) in enumerate(zip(f["landmarks", "position"], f["landmarks", "mask"])):
        if not on:
            continue
        col, size, edge = "#f4a261", 110, "black"
        if goal is not None:
            col, size, edge = ("gold", 140, "black") if goal[j] else ("#bbbbbb", 90, "#666666")
        elif colours is not None:
            col = LM_COLOURS[int(colours[j].argmax()) % len(LM_COLOURS)]
        ax.scatter(*p, marker="s", s=size, c=col, edgecolors=edge, depthshade=False, alpha=0.55)
    traj = np.stack([fr["lead", "position"] for fr in frames])  # [T, n, 3]
    for i, on in enumerate(f["lead", "mask"]):
        if not on:
            continue
        col = AGENT_COLOURS[i % len(AGENT_COLOURS)]
        ax.plot(traj[:, i, 0], traj[:, i, 1], traj[:, i, 2], color=col, linewidth=1.2, alpha=0.8)
        ax.scatter(*traj[-1, i], s=60, c=col, edgecolors="black", depthshade=False, zorder=5)
    if ("adversary", "position") in f:
        adv = np.stack([fr["adversary", "position"] for fr in frames])[:, 0]
        ax.plot(adv[:, 0], adv[:, 1], adv[:, 2], color="#d62728", linewidth=1.5, linestyle="--")
        ax.scatter(*adv[-1], s=80, c="#d62728", edgecolors="black", depthshade=False)
    rates = "".join(f"  {k} {v:.0%}" for k, v in f["rates"].items())
    ax.set_title(f"{title} — step {f['step']}/{cfg.max_steps}{rates}", fontsize=9)


def render(scenario: str = "deception", n_agents: int = 6, seed: int = 0, out: str = "docs/img",
           fps: int = 8, run_dir: str = "", **overrides) -> tuple[Path, Path]:
    """Fly one episode and write ``<out>/<name>.png`` and ``.gif`` (name: the scenario, ``<scenario>_<algo>`` for a
    trained run)."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.figure import Figure
    from tqdm import tqdm

    frames, env, pilot = rollout_frames(scenario, n_agents, seed, run_dir, **overrides)
    scenario = env.scenario.name
    name = f"{scenario}_{pilot}" if run_dir else scenario
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    title = f"{scenario}, N={int(frames[0]['lead', 'mask'].sum())}, {pilot}"
    fig = Figure(figsize=(7, 5.5), dpi=100)  # not pyplot's: headless, nothing to close
    ax = fig.add_subplot(projection="3d")
    draw(ax, frames, env, title)
    ax.view_init(elev=28, azim=-60)
    png, gif = outdir / f"{name}.png", outdir / f"{name}.gif"
    fig.savefig(png, bbox_inches="tight")
    bar = tqdm(total=len(frames), desc=f"render {scenario}", leave=False)

    def update(t):
        draw(ax, frames[: t + 1], env, title)
        ax.view_init(elev=28, azim=-60 + t * 0.75)
        bar.update(1)

    FuncAnimation(fig, update, frames=len(frames)).save(gif, writer=PillowWriter(fps=fps))
    bar.close()
    return png, gif


def main(argv: list[str]) -> int:
    a = parse_kv(argv, {"scenario": (str, "deception"), "n_agents": (int, 0), "seed": (int, 0),
                        "out": (str, "docs/img"), "fps": (int, 8), "run_dir": (str, "")})
    require(a["fps"] >= 1, f"fps must be >= 1, got {a['fps']}")
    png, gif = render(**a)
    print(f"wrote {png} and {gif}")
    return 0


if __name__ == "__main__":
    run_cli(main)

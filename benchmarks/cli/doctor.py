"""`mgu doctor`: which GL backend and renderer this machine gives, and what a render costs."""

from __future__ import annotations

import time

from kitchen_sim import render  # chooses MUJOCO_GL first

# isort: split

import mujoco

from kitchen_sim import constants as C


def run_doctor() -> int:
    """Print the rendering set-up; return a process exit code (non-zero when rendering fails)."""
    from kitchen_sim.env import KitchenEnv

    print(f"MUJOCO_GL        {render.BACKEND or '(unset)'}")
    works = {b: render.probe(b) for b in render.BACKENDS}  # each in a child process
    print("backends         " + ", ".join(f"{b} {'works' if ok else 'fails'}"
                                          for b, ok in works.items()))
    print(f"mujoco           {mujoco.__version__}")
    try:
        info = render.gl_info()
        print(f"GL_VENDOR        {info['vendor']}")
        print(f"GL_RENDERER      {info['renderer']}")
        print(f"GL_VERSION       {info['version']}")
        if "llvmpipe" in info["renderer"].lower() or "softpipe" in info["renderer"].lower():
            print("                 (software rendering: fine for 48x64 views)")
        env = KitchenEnv("lid_opening")
        env.reset(seed=0)
        for cam in C.CAMERAS:
            h, w = C.CAMERA_SHAPES[cam]
            env._renderer.render(env.physics.data, cam, h, w)  # warm-up
            t = time.perf_counter()
            n = 200
            for _ in range(n):
                env._renderer.render(env.physics.data, cam, h, w)
            print(f"render {cam:<5}     {(time.perf_counter() - t) / n * 1e3:.3f} ms  ({h}x{w})")
        env.close()
    except Exception as exc:  # any GL failure ends here with the fix
        print(f"\nRENDERING FAILED: {exc}\n")
        if not isinstance(exc, render.RenderBackendError):  # whose message ends with the hint
            print(render.INSTALL_HINT)
        return 1
    print("\nOK: headless rendering works.")
    return 0

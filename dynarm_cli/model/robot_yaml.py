"""Write an imported robot as a commented ``robot.yaml`` (the layout of ``robots/dynarm3``).

The comments say what the import guessed: where each rotor, vectoring and skeleton joint came
from, the σ rule and spin of each rotor, why the end-effector frame was chosen, and that the torque
limits are the URDF's single ``effort`` (rated = peak). The text reads back with
:func:`~dynarm_cli.model.robot_spec.load_robot_spec` into the same spec (tested).
"""

from __future__ import annotations

import json
import textwrap

from dynarm_cli.model.robot_import import RobotImport
from dynarm_cli.model.robot_spec import JointEntry


def _num(x: float) -> str:
    """A YAML float PyYAML reads back as a float (``1.0e-05``, never ``1e-05``)."""
    text = repr(float(x))
    mantissa, e, exponent = text.partition("e")
    if e and "." not in mantissa:
        text = f"{mantissa}.0e{exponent}"
    return text


def _str(s: str) -> str:
    """A YAML scalar for ``s``: plain when it is an identifier-like path, else JSON-quoted."""
    plain = s and all(c.isalnum() or c in "_./-" for c in s) and s[0] not in "-.!&*"
    return s if plain else json.dumps(s)


def _joint(j: JointEntry) -> str:
    return (
        f"{{name: {j.name}, rated_torque: {_num(j.rated_torque)}, "
        f"peak_torque: {_num(j.peak_torque)}, velocity: {_num(j.velocity)}}}"
    )


def _comment(text: str, indent: str = "") -> list[str]:
    return [f"{indent}# {line}" for line in textwrap.wrap(text, 96 - len(indent))]


def render_robot_yaml(imp: RobotImport) -> str:
    """The robot file of ``imp`` as YAML text with the import's guesses as comments."""
    spec = imp.spec
    args = " ".join(f"{k}:={v}" for k, v in spec.xacro_args.items())
    lines = [
        f"# imported by `dynarm robot import` from {imp.source.name}"
        + (f" ({args})" if args else ""),
        "# What the import guessed is said in comments; check them before relying on the robot.",
        f"name: {spec.name}",
        f"urdf: {_str(spec.urdf)}",
    ]
    if spec.xacro_args:
        lines.append("xacro_args:")
        lines += [f"  {k}: {json.dumps(v)}" for k, v in spec.xacro_args.items()]
    lines += _comment(f"end effector: {imp.end_effector_reason}.")
    lines.append(f"end_effector_frame: {spec.end_effector_frame}")
    lines += _comment(
        "Skeleton joints: the revolute joints that are no rotor's vectoring joints, in the "
        "file's order. Limits from the URDF <limit effort velocity>: a URDF gives one torque "
        "limit, so rated_torque = peak_torque = effort [N·m]; lower rated_torque where the "
        "actuator's rated torque is below its peak."
    )
    lines.append("skeleton_joints:")
    lines += [f"  - {_joint(j)}" for j in spec.skeleton_joints]
    lines += _comment(
        "The rotor joints, welded at angle 0: the propellers are not degrees of freedom of the "
        "arm (their spin's gyroscopic torque is not modelled)."
    )
    lines.append("locked_joints: [" + ", ".join(spec.locked_joints) + "]")
    lines += _comment(
        "Rotors: continuous joints rotor<N> with child link thrust<N> (the rotor frame, thrust "
        "along its +z), in the order of N; thrust_min/max = the rotor joint's <limit lower "
        f"upper> [N]; {imp.sigma_rule}. Vectoring joints: the revolute joints between the "
        "skeleton link link<k> and the rotor (limits as for the skeleton joints)."
    )
    lines.append("rotors:")
    for entry, rotor in zip(spec.rotors, imp.rotors, strict=True):
        spin = "+z (counter-clockwise" if rotor.spin > 0 else "-z (clockwise"
        lines.append(f"  # {rotor.joint}: axis {spin} seen from above), on {rotor.skeleton_link}")
        lines += [
            f"  - name: {entry.name}",
            f"    frame: {entry.frame}",
            f"    thrust_min: {_num(entry.thrust_min)}",
            f"    thrust_max: {_num(entry.thrust_max)}",
            f"    sigma: {_num(entry.sigma)}",
        ]
        if entry.vectoring_joints:
            lines.append("    vectoring_joints:")
            lines += [f"      - {_joint(j)}" for j in entry.vectoring_joints]
        else:
            lines.append("    vectoring_joints: []")
    return "\n".join(lines) + "\n"

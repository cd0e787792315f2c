"""The MuJoCo side of mhandling: scenes, kinematics, collision, grasps and step conversion,
motions, execution, worlds, pictures and videos. Everything that imports ``mujoco`` or
``mink`` lives in this subpackage; the planning core does not import it.
"""

"""Scenes: the builder of a scenario's MuJoCo scene (through ``MjSpec``) and the one naming
scheme of generated scenes. See docs/scenes.md."""

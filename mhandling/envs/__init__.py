"""The Gymnasium environments: ``HandlingEnv`` and ``RandomFactoryEnv``, the decision core, the
backends, rendering, registration and random factories. See docs/environments.md."""

"""mulebot: software stack for a four-legged delivery robot with two arms."""

__version__ = "0.1.0"

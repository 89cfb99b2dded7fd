"""The Zenoh services of mulebot: one package per service, plus ``services.common``, the frame they share."""

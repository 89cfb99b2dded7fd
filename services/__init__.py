"""The Zenoh services of mulebot: one package per service, each a pure core and a thin node on
:mod:`mulebot.bus`, the frame they share."""

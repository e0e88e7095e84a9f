"""The contract's names, but a physics package that is not installed: fmi2Instantiate fails
and must say why."""

from StaticTruck import StaticTruck


class MissingModuleTruck(StaticTruck):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if kwargs["instance_name"] != "dummyInstance":  # not the builder's own instance
            import no_such_physics_package  # noqa: F401

"""Scene builders: ``sphjax.scenes.<name>(*, keyword=default, ...) -> Scene``; the defaults are the
recommended choices (shared ones in `sphjax.scenes.defaults`). Builders never run anything.
A scene of one's own: `scene_from_geometry` (walls as shapes, phases as regions; docs/own-scene.md)."""
from . import defaults
from .capillary import capillary_rise
from .custom import scene_from_geometry, scene_from_particles
from .cylinder import drop_on_cylinder
from .drops import periodic_drop, square_drop
from .hydrostatic import hydrostatic_column
from .inclined import inclined_drop
from .wetting import sessile_drop, spreading_drop, symmetric_reference

__all__ = ["SCENES", "capillary_rise", "defaults", "drop_on_cylinder", "get", "hydrostatic_column", "inclined_drop", "periodic_drop",
           "scene_from_geometry", "scene_from_particles", "sessile_drop", "spreading_drop", "square_drop",
           "symmetric_reference"]

SCENES = {"periodic-drop": periodic_drop, "square-drop": square_drop, "sessile-drop": sessile_drop,
          "spreading-drop": spreading_drop, "hydrostatic-column": hydrostatic_column, "inclined-drop": inclined_drop,
          "drop-on-cylinder": drop_on_cylinder, "capillary-rise": capillary_rise}


def get(name: str):
    """The builder for a CLI name (``periodic-drop``) or function name (``periodic_drop``)."""
    import difflib
    key = name.replace("_", "-")
    if key not in SCENES:
        close = difflib.get_close_matches(key, list(SCENES), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise ValueError(f"unknown scene '{name}'{hint} Available: {', '.join(SCENES)}")
    return SCENES[key]

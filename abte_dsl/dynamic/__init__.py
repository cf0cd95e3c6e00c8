"""Dynamic Disaster Rescue: a world that changes under the plan, as the package's own plugin ``dynamic``.

Written with the plugin API alone (:mod:`abte_dsl.plugins`), as a user's plugin would be, and loaded
when a scenario names it (``<scenario plugins="dynamic">``). Each element is seeded and deterministic,
and each is something rescue robots face (docs/world.md, "Dynamic Disaster Rescue"):

* hidden victims (:mod:`.victims`): tasks unknown until a robot within the sensing radius scans
  (``Scan``) or executes a Search task near them; a revealed victim is auctioned among the live robots
  mid-mission; the fitness term ``found`` counts the victims a robot revealed;
* collapses (:mod:`.collapses`): obstacles that come down at given times, or at times and places a
  seeded process draws, blocking routes that were free when the plan was made;
* unreliable execution (:mod:`.unreliable`): an ``Execute<Type>`` attempt fails with a probability that
  falls with the robot's capability for the type, its time and energy spent.

Energy is the charging example's (``examples/charging``: ``plugins="dynamic charging"``). This stage
may import the world and every stage below it.
"""

from ..plugins import Plugin
from .collapses import COLLAPSE, COLLAPSES
from .unreliable import UNRELIABLE
from .victims import FOUND, SCAN, VICTIMS

plugin = Plugin("dynamic", leaves=(SCAN,), elements=(VICTIMS, COLLAPSE, COLLAPSES, UNRELIABLE), terms=(FOUND,),
                description="Dynamic Disaster Rescue: hidden victims, collapses, unreliable execution")

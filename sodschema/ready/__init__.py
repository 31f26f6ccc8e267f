"""A detailed model made game-ready: levels of detail by simplification (:mod:`.levels`),
textures the game can load (:mod:`.pictures`), hardpoints from a stock ship
(:mod:`.hardpoints`), the geometric error of a level (:mod:`.quality`), and the whole run to a
mod folder laid out as the game's (:mod:`.pipeline`). ``docs/ready.md`` describes them."""

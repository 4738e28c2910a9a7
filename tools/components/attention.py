"""The attention codelet concerned with the whole situation (paper section 2.4), as an external
lida component: each cycle it brings the CSM's whole situation to the Global Workspace as one
coalition, named after its instance, of activation base_activation + structure_bonus ×
(structures in the situation), from the agent's `[attention]` table: the built-in `attention`.
Used by agent_configs/graphs/python_attention.toml. Needs `pip install ./tools/python`."""

from lida_component import Component
from lida_component.messages import Situation


def coalition(situation: Situation, name: str, attention: dict) -> dict:
    """The coalition (its body) the codelet `name` forms from one situation."""
    structures = bin(situation.structures).count("1")
    activation = attention["base_activation"] + attention["structure_bonus"] * float(structures)
    return {"codelet": name, "content": situation, "activation": activation}


def main() -> None:
    c = Component()
    attention = c.config["attention"]
    c.on(situation=Situation)(lambda situation: coalition(situation, c.name, attention))
    c.run()


if __name__ == "__main__":
    main()

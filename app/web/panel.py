"""The widgets of one tab's control panel (no behaviour: :mod:`app.web.tab` wires them).

Typed values are text fields inside viser forms: a form commits when Enter is pressed in one
of its fields or its Apply button is pressed, never on a keystroke (the browser's number
inputs send every keystroke, ``0`` of ``0.9``, and drop an exponent's ``e``). The planner's
form holds every parameter :class:`~controllers.navigation.config.PlannerConfig` declares
(:mod:`app.web.planner_fields`): a text field per number, a dropdown per choice (``mode``,
``barrier``, ...), applied with the form like the typed values.
"""

from __future__ import annotations

import numpy as np
import viser

from app.web import edits
from app.web.inputs import parse_number
from app.web.planner_fields import PlannerField, planner_fields
from controllers.errors import StepsafeError

FIELDS = {
    # key: (label, folder)
    "speed": ("Speed [x real time]", "run"),
    "preview_n": ("Preview steps", "run"),
    "a": ("a [m]", "obstacle"),
    "b": ("b [m]", "obstacle"),
    "vx": ("vx [m/s]", "obstacle"),
    "vy": ("vy [m/s]", "obstacle"),
}
"""The run's and the obstacle's typed number fields: key -> (label, form). The planner's are
:data:`PLANNER`."""
PLANNER: dict[str, PlannerField] = {f.name: f for f in planner_fields()}
"""The planner form's fields by :class:`PlannerConfig` field name."""


class Panel:
    """One tab's widgets, added to ``gui`` (a client's ``client.gui``, or a server's for tests).

    Attributes: buttons by name (``play``, ``apply_planner`` ...), ``fields`` (key -> text
    handle, see :data:`FIELDS`, or a planner field's text or dropdown handle, see
    :data:`PLANNER`), ``forms`` (``run``, ``planner``, ``obstacle``, ``path``); markdown:
    ``state_md`` (the planner state banner), ``status_md``, ``alert_md``, ``counter_md``,
    ``limits_md`` (the walker's limits), ``messages_md``.
    """

    def __init__(self, gui: viser.GuiApi, scene_labels: tuple[str, ...]) -> None:
        gui.add_markdown("**stepsafe**: D-CBF footstep planning, MuJoCo biped")
        self.state_md = gui.add_markdown("")
        self.status_md = gui.add_markdown("")
        self.alert_md = gui.add_markdown("")
        self.counter_md = gui.add_markdown("")
        self.plot = gui.add_uplot(
            data=(np.zeros(2), np.zeros(2), np.zeros(2)),
            series=(
                viser.uplot.Series(label="step"),
                viser.uplot.Series(label="min B", stroke="orange", scale="B"),
                viser.uplot.Series(label="V [m^2]", stroke="steelblue", scale="V"),
            ),
            scales={"x": {"time": False}, "B": {"auto": True}, "V": {"auto": True}},
            axes=({}, {"scale": "B"}, {"scale": "V", "side": 1}),
            title="barrier and V, last steps",
            aspect=2.0,
        )
        self.fields: dict[str, viser.GuiTextHandle | viser.GuiDropdownHandle] = {}
        self.forms: dict[str, viser.GuiFormHandle] = {}
        with gui.add_folder("Run"):
            self.play = gui.add_button("Play")
            self.pause = gui.add_button("Pause")
            self.step = gui.add_button("Step")
            self.reset = gui.add_button("Reset")
            with self._form(gui, "run", "Run settings (Enter applies)"):
                self.apply_run = gui.add_button("Apply run settings")
        with gui.add_folder("Planner"):
            self.limits_md = gui.add_markdown("")
            with self._form(gui, "planner", "Planner, next step (Enter applies)"):
                self.apply_planner = gui.add_button("Apply parameters")
        with gui.add_folder("Obstacles"):
            self.obstacle = gui.add_dropdown("Obstacle", ("-",))
            with self._form(gui, "obstacle", "Selected obstacle (Enter applies)"):
                self.apply_obstacle = gui.add_button("Apply to obstacle")
            self.add_obstacle = gui.add_button("Add (click ground)")
            self.delete_obstacle = gui.add_button("Delete selected")
        with gui.add_folder("Path"):
            self.draw_path = gui.add_button("Draw (click points)")
            self.finish_path = gui.add_button("Finish drawing")
            self.clear_path = gui.add_button("Clear drawing")
            with gui.add_form("Points (Enter applies)") as form:
                self.forms["path"] = form
                self.points = gui.add_text("Points x, y; ...", "")
                self.spline = gui.add_checkbox("Spline", False)
                self.closed = gui.add_checkbox("Closed", False)
                self.apply_points = gui.add_button("Apply points")
        with gui.add_folder("Scene and export"):
            self.picker = gui.add_dropdown("Scene", scene_labels, initial_value=scene_labels[0])
            self.load = gui.add_button("Load scene")
            self.rescan = gui.add_button("Rescan user folder")
            self.csv = gui.add_button("Download trace CSV")
            self.json = gui.add_button("Download trace JSON")
            self.toml = gui.add_button("Download scene TOML")
        self.messages_md = gui.add_markdown("")

    def _form(self, gui: viser.GuiApi, name: str, label: str) -> viser.GuiFormHandle:
        """A form holding the text fields of :data:`FIELDS` that belong to ``name``; the
        caller adds its Apply button inside the returned context."""
        form = gui.add_form(label)
        self.forms[name] = form
        with form:
            for key, (text, where) in FIELDS.items():
                if where == name:
                    self.fields[key] = gui.add_text(text, "")
            if name == "planner":
                for key, f in PLANNER.items():
                    if f.kind == "choice":
                        self.fields[key] = gui.add_dropdown(f.label, f.options)
                    else:
                        self.fields[key] = gui.add_text(f.label, "")
        return form


def field_keys(form: str) -> tuple[str, ...]:
    """The field keys of ``form`` (:data:`FIELDS`, and :data:`PLANNER` for ``planner``)."""
    if form == "planner":
        return tuple(PLANNER)
    return tuple(k for k, (_, where) in FIELDS.items() if where == form)


def parse_field(key: str, text: str) -> object:
    """The value typed into field ``key`` (:class:`~app.web.edits.EditError` if it does not
    parse)."""
    if key in PLANNER:
        try:
            return PLANNER[key].parse(text)
        except StepsafeError as exc:
            raise edits.EditError(str(exc)) from None
    return parse_number(FIELDS[key][0], text, integer=key == "preview_n")


def edit_for(key: str, value: object, selected: int | None) -> edits.Edit:
    """The edit that sets field ``key`` to ``value`` (``selected``: the tab's obstacle)."""
    if key == "speed":
        return edits.SetSpeed(value)  # type: ignore[arg-type]
    if key == "preview_n":
        return edits.SetPreview(int(value))  # type: ignore[arg-type]
    if key in PLANNER:
        return edits.SetParameters(**{key: value})
    raise KeyError(key)

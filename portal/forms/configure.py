"""The configuration page's form: what a person types, turned into a planning request.

The form only reads the request (numbers, which nodes, their order); every rule of
planning — ranges, eligibility, fingerprint clashes — is the planning service's
(``configs.services.plan_configuration``), whose messages are shown beside the field.
Without a script the order is a position number per node; the page's script keeps those
numbers in step with drag and drop and the keyboard.
"""

from __future__ import annotations

from django import forms
from django.utils.html import format_html_join
from django.utils.safestring import mark_safe

from configs.choices import PARAMETERS, Modulation, Parameter
from nodes.models import Node

# The modulations the page offers, one tab each (turning a light off is not a planning request here).
MODULATIONS = [(Modulation.PWM.value, "PWM"), (Modulation.SIN.value, "Sine")]
STEP_PREFIX = "step_"
POSITION_PREFIX = "position_"


DISABLED_BADGE = mark_safe('<span class="state state-bad">disabled</span>')


class ConfigurationForm(forms.Form):
    modulation = forms.ChoiceField(choices=MODULATIONS, initial=Modulation.PWM.value, widget=forms.RadioSelect)
    frequency_hz = forms.IntegerField(required=False, label="Frequency (Hz)")
    duty_cycle_pct = forms.IntegerField(required=False, label="Duty cycle (%)")
    amplitude_pct = forms.IntegerField(required=False, label="Amplitude (%)")
    phase_deg = forms.IntegerField(required=False, label="Phase (°)")
    nodes = forms.MultipleChoiceField(required=False, widget=forms.CheckboxSelectMultiple, label="Nodes")
    allow_duplicates = forms.BooleanField(
        required=False, label="Allow a fingerprint another node already shows (receivers cannot tell them apart)"
    )
    note = forms.CharField(required=False, max_length=2000, widget=forms.Textarea(attrs={"rows": 2}), label="Note")

    def __init__(self, *args, testbed_nodes: list[Node], **kwargs):
        super().__init__(*args, **kwargs)
        self.testbed_nodes = list(testbed_nodes)
        self.fields["nodes"].choices = [(str(node.pk), node.name) for node in self.testbed_nodes]
        for parameter in Parameter:
            self.fields[STEP_PREFIX + parameter.value] = forms.IntegerField(
                required=False, label=f"Step: {parameter.label}"
            )
        for index, node in enumerate(self.testbed_nodes, start=1):
            self.fields[POSITION_PREFIX + str(node.pk)] = forms.IntegerField(
                required=False, initial=index, label=f"Position of {node.name}"
            )

    # --- what the template shows

    def node_entries(self) -> list[dict]:
        """The testbed's nodes in the order the person set (by their position numbers), each with
        its checkbox state and the position it shows."""
        chosen = set(self.data.getlist("nodes")) if self.is_bound else set()
        entries = []
        for index, node in enumerate(self.testbed_nodes):
            name = POSITION_PREFIX + str(node.pk)
            # The raw value as typed (kept after a refusal), or the node's place in the list.
            value = self.data.get(name, "") if self.is_bound else index + 1
            entries.append(
                {"node": node, "checked": str(node.pk) in chosen, "name": name, "value": value, "key": (index,)}
            )
        if self.is_bound:
            for entry in entries:
                typed = _integer(entry["value"])
                entry["key"] = (typed if typed is not None else len(entries) + 1, *entry["key"])
        return sorted(entries, key=lambda entry: entry["key"])

    def node_order_html(self) -> str:
        """The node list's items. Built with ``format_html_join`` rather than a template loop:
        a testbed of 1 000 nodes took the template engine about 0.5 s."""
        return format_html_join(
            "\n",
            '<li class="node-entry" data-node="{pk}" data-name="{name}">'
            '<button type="button" class="handle" hidden aria-label="Move {name} (arrow keys)" '
            'aria-describedby="order-help">↕</button>'
            '<label class="node-choice"><input type="checkbox" name="nodes" value="{pk}"{checked} '
            'aria-describedby="errors-nodes"> <span class="node-name">{name}</span> <code>{dev_eui}</code></label>'
            "{disabled}"
            '<span class="muted now">now: {now}</span>'
            '<label class="position" for="id_{field}">Position '
            '<input type="number" step="1" inputmode="numeric" class="position-input" name="{field}" '
            'id="id_{field}" value="{value}"></label></li>',
            (
                {
                    "pk": entry["node"].pk,
                    "name": entry["node"].name,
                    "dev_eui": entry["node"].dev_eui,
                    "checked": mark_safe(" checked") if entry["checked"] else "",
                    "disabled": "" if entry["node"].enabled else DISABLED_BADGE,
                    "now": getattr(entry["node"], "intended_light", "") or "no light yet",
                    "field": entry["name"],
                    "value": entry["value"],
                }
                for entry in self.node_entries()
            ),
        )

    def step_fields(self) -> list[forms.BoundField]:
        return [self[STEP_PREFIX + parameter.value] for parameter in Parameter]

    # --- reading the request

    def clean(self):
        cleaned = super().clean()
        by_pk = {str(node.pk): node for node in self.testbed_nodes}
        chosen = [by_pk[pk] for pk in cleaned.get("nodes") or [] if pk in by_pk]
        positions = {}
        for node in chosen:
            value = cleaned.get(POSITION_PREFIX + str(node.pk))
            if value is None:
                self.add_error("nodes", f"Give {node.name} a position (a whole number).")
            else:
                positions.setdefault(value, []).append(node)
        for value, same in sorted(positions.items()):
            if len(same) > 1:
                names = " and ".join(node.name for node in same)
                self.add_error("nodes", f"{names} both have position {value}; give each node its own.")
        cleaned["ordered_nodes"] = sorted(chosen, key=lambda node: cleaned.get(POSITION_PREFIX + str(node.pk)) or 0)
        return cleaned

    def plan_kwargs(self) -> dict:
        """The planning request, as ``plan_configuration`` and ``create_configuration`` take it:
        only the parameters (and steps) of the chosen modulation — the other tab's fields are ignored."""
        data = self.cleaned_data
        modulation = data["modulation"]
        accepted = PARAMETERS[Modulation(modulation)]
        step = {
            parameter.value: data[STEP_PREFIX + parameter.value]
            for parameter in accepted
            if data.get(STEP_PREFIX + parameter.value) is not None
        }
        return {
            "modulation": modulation,
            "nodes": data["ordered_nodes"],
            **{parameter.value: data.get(parameter.value) for parameter in accepted},
            "step": step,
            "allow_duplicates": data["allow_duplicates"],
        }

    def errors_by_field(self, service_errors: dict[str, list[str]] | None = None) -> dict[str, list[str]]:
        """Every message, the form's and the service's, under the slot it is shown in: each
        field's own, ``step`` for the steps, ``nodes`` for the choice and order of nodes, and
        ``general`` for the rest."""
        slots: dict[str, list[str]] = {name: [] for name in ERROR_SLOTS}
        for name, messages in [*self.errors.items(), *(service_errors or {}).items()]:
            if name.startswith(STEP_PREFIX):
                name = "step"
            elif name.startswith(POSITION_PREFIX):
                name = "nodes"
            slots[name if name in slots else "general"].extend(messages)
        return slots


ERROR_SLOTS = (
    "general",
    "modulation",
    *Parameter.values,
    "step",
    "nodes",
    "allow_duplicates",
    "note",
)


def _integer(value) -> int | None:
    try:
        return int(value)
    except (TypeError, ValueError):
        return None

"""The one YAML writer of the suite: block style, keys in insertion order, no anchors/aliases.

PyYAML's safe_dump writes an object that occurs twice in the data (the same dict or list)
once with an anchor (&id001) and then as an alias (*id001). That is valid YAML, but readers
that are not full YAML parsers (and people) stumble over it, and rosbag2's own
metadata.yaml never uses aliases. Every YAML file the suite writes goes through dump(),
which writes each occurrence in full.
"""
import yaml


class _NoAliasDumper(yaml.SafeDumper):
    """SafeDumper that never emits anchors or aliases."""

    def ignore_aliases(self, data):
        """Treat every object as new, so repeated objects are written out in full."""
        return True


class _FlatListDumper(_NoAliasDumper):
    """_NoAliasDumper writing each list of scalars on one line (``[1.0, 0.0, 0.0]``)."""


def _list(dumper, data):
    flat = all(v is None or isinstance(v, (bool, int, float, str)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flat)


_FlatListDumper.add_representer(list, _list)


def dump(data, stream=None, flat_lists=False):
    """Dump `data` as block-style YAML without anchors/aliases, keys in insertion order.

    Returns the text when `stream` is None, else writes it to the stream. ``flat_lists``:
    each list of scalars on one line (a matrix parameter stays readable).
    """
    return yaml.dump(data, stream, Dumper=_FlatListDumper if flat_lists else _NoAliasDumper,
                     sort_keys=False, default_flow_style=False, allow_unicode=True,
                     width=1000 if flat_lists else 80)

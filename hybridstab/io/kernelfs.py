"""Kernel pseudo-file systems (/proc, /sys, tracefs, ...): their "regular files" are interfaces to
the kernel, and a read of one can block forever (/proc/kmsg, tracefs's trace_pipe) or never end,
so no file a user names as input is read from them."""

from __future__ import annotations

import functools
import os

#: file system types whose files are kernel interfaces rather than stored data
KERNEL_FILESYSTEMS = frozenset({"proc", "sysfs", "debugfs", "tracefs", "securityfs", "configfs", "cgroup",
                                "cgroup2", "pstore", "bpf", "efivarfs", "fusectl", "binfmt_misc", "rpc_pipefs"})


def kernel_filesystem(info: os.stat_result) -> str | None:
    """The type of the kernel pseudo-file system holding the file ``info`` describes, or None."""
    return _kernel_devices().get(info.st_dev)


@functools.cache
def _kernel_devices() -> dict[int, str]:
    """Device number -> type of every kernel pseudo-file system mounted (from
    /proc/self/mountinfo; where that cannot be read, those of /proc and /sys)."""
    devices: dict[int, str] = {}
    try:
        with open("/proc/self/mountinfo", encoding="utf-8", errors="replace") as f:
            lines = f.read(4 << 20).splitlines()
    except OSError:
        lines = []
    for line in lines:
        fields = line.split()
        if "-" not in fields[6:]:
            continue
        fstype = fields[fields.index("-", 6) + 1]
        major, _, minor = fields[2].partition(":")
        if fstype in KERNEL_FILESYSTEMS and major.isdigit() and minor.isdigit():
            devices[os.makedev(int(major), int(minor))] = fstype
    for root, fstype in (("/proc", "proc"), ("/sys", "sysfs")):
        try:
            device = os.stat(root).st_dev
        except OSError:                 # not mounted here: nothing to refuse under it
            continue
        devices.setdefault(device, fstype)
    return devices

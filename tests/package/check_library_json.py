#!/usr/bin/env python3
"""Checks library.json, the PlatformIO manifest, without PlatformIO.

PlatformIO cannot be installed on the build machines (no Debian package, and PyPI is out of
reach), so `pio pkg pack` cannot validate the manifest here. This script checks it against the
fields that PlatformIO's library.json documentation describes (name, version, description,
keywords, repository, authors, license, frameworks, platforms, headers, build, export) with
the same types, lengths and character sets, plus this project's own rules:

  * the version equals CMake's project version (--version);
  * build.includeDir and build.srcDir are directories, every listed header exists in includeDir;
  * every export.include entry matches a file (examples/ may still be empty), and the exported
    set holds every public header, the manifest, README.md and LICENSE, and nothing from tests,
    benchmarks, io, port, firmware, tools, scripts or build directories;
  * with --cxx, the exported files alone are copied to a scratch folder, and
    tests/package/consumer/main.cpp is compiled against them with the manifest's build.flags
    and run, and one file including every exported header is compiled: the export list is
    complete enough for a user's program;
  * with --cross-cxx (and --cross-flags, e.g. "-mcpu=cortex-m4 -mthumb ..."), the same for a
    bare-metal target, in place of PlatformIO's own build for a board: every exported header
    is compiled with -ffreestanding, and tests/package/consumer/cortex_m_main.cpp is compiled
    without exceptions or RTTI and linked with newlib-nano (--specs=nano.specs
    --specs=nosys.specs), not run.

Exit status 0 when everything holds, 1 otherwise (each problem is printed).
"""

import argparse
import fnmatch
import json
import os
import re
import shlex
import shutil
import subprocess
import sys

SEMVER = re.compile(
    r"^(0|[1-9]\d*)\.(0|[1-9]\d*)\.(0|[1-9]\d*)"
    r"(?:-[0-9A-Za-z-]+(?:\.[0-9A-Za-z-]+)*)?(?:\+[0-9A-Za-z-]+(?:\.[0-9A-Za-z-]+)*)?$")
NAME = re.compile(r"^[A-Za-z0-9](?:[A-Za-z0-9-]*[A-Za-z0-9])?$")
KEYWORD = re.compile(r"^[a-z\d\-+. ]+$")
PLATFORM_OR_FRAMEWORK = re.compile(r"^(?:[a-z\d\-_]+|\*)$")
SPDX_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9.\-+]*$")
# Directories that must never reach a user's project through the PlatformIO package.
NOT_EXPORTED = ("tests", "benchmarks", "io", "port", "firmware", "tools", "scripts", ".ci")
# Entries of export.include that may match nothing yet (the folder has no files so far).
MAY_BE_EMPTY = {"examples"}


class Checker:
    def __init__(self):
        self.errors = []
        self.checks = 0

    def expect(self, ok, message):
        self.checks += 1
        if not ok:
            self.errors.append(message)
        return ok


def no_duplicate_keys(pairs):
    keys = [k for k, _ in pairs]
    dupes = sorted({k for k in keys if keys.count(k) > 1})
    if dupes:
        raise ValueError("duplicate keys: " + ", ".join(dupes))
    return dict(pairs)


def as_list(value):
    """PlatformIO accepts a comma-separated string or an array for list fields."""
    if isinstance(value, str):
        return [item.strip() for item in value.split(",")]
    return value


def check_string(c, manifest, key, max_len, required=True):
    if key not in manifest:
        c.expect(not required, f"'{key}' is required")
        return None
    value = manifest[key]
    if c.expect(isinstance(value, str) and 1 <= len(value) <= max_len,
                f"'{key}' must be a string of 1..{max_len} characters"):
        return value
    return None


def check_list_field(c, manifest, key, pattern, max_len=50):
    if key not in manifest:
        return
    items = as_list(manifest[key])
    if not c.expect(isinstance(items, list) and items, f"'{key}' must be a string or a non-empty array"):
        return
    for item in items:
        c.expect(isinstance(item, str) and 1 <= len(item) <= max_len and pattern.match(item),
                 f"'{key}' entry {item!r} must be 1..{max_len} characters of {pattern.pattern}")


def matches(rel, patterns):
    """True when the path or one of its parent folders matches a glob pattern."""
    parts = rel.split("/")
    prefixes = ["/".join(parts[: i + 1]) for i in range(len(parts))]
    return any(fnmatch.fnmatchcase(p, pat) for p in prefixes for pat in patterns)


def exported_files(root, include, exclude):
    """The files `pio pkg pack` would ship: under an include pattern, under no exclude one."""
    files = []
    for dirpath, dirnames, filenames in os.walk(root):
        rel_dir = os.path.relpath(dirpath, root).replace(os.sep, "/")
        rel_dir = "" if rel_dir == "." else rel_dir + "/"
        # Prune version control and excluded folders early (build trees can be large).
        dirnames[:] = sorted(d for d in dirnames
                             if d != ".git" and not matches(rel_dir + d, exclude))
        for name in sorted(filenames):
            rel = rel_dir + name
            if (not include or matches(rel, include)) and not matches(rel, exclude):
                files.append(rel)
    return files


def check_manifest(c, root, manifest, cmake_version):
    name = check_string(c, manifest, "name", 50)
    if name is not None:
        c.expect(NAME.match(name) and "--" not in name,
                 f"'name' {name!r}: letters, digits and single inner dashes only")
        c.expect(name == "ridgeline", f"'name' is {name!r}, expected 'ridgeline'")

    version = check_string(c, manifest, "version", 20)
    if version is not None:
        c.expect(SEMVER.match(version), f"'version' {version!r} is not semantic versioning")
        c.expect(version == cmake_version,
                 f"'version' {version!r} differs from the CMake project version {cmake_version!r}")

    check_string(c, manifest, "description", 255)

    keywords = manifest.get("keywords")
    c.expect(isinstance(keywords, list), "'keywords' must be an array")
    check_list_field(c, manifest, "keywords", KEYWORD)

    repo = manifest.get("repository")
    if c.expect(isinstance(repo, dict), "'repository' must be an object with 'type' and 'url'"):
        c.expect(repo.get("type") in ("git", "hg", "svn"), "'repository.type' must be git, hg or svn")
        url = repo.get("url")
        c.expect(isinstance(url, str) and 1 <= len(url) <= 255 and re.match(r"^(https?|git|ssh)://", url),
                 "'repository.url' must be a URL of at most 255 characters")

    for author in manifest.get("authors", []):
        c.expect(isinstance(author, dict) and isinstance(author.get("name"), str)
                 and 1 <= len(author["name"]) <= 50, "each of 'authors' needs a 'name' of 1..50 characters")

    license_id = check_string(c, manifest, "license", 255)
    if license_id is not None:
        c.expect(SPDX_ID.match(license_id), f"'license' {license_id!r} is not an SPDX identifier")
        license_file = os.path.join(root, "LICENSE")
        if c.expect(os.path.isfile(license_file), "LICENSE is missing"):
            with open(license_file, encoding="utf-8") as f:
                first = f.readline().strip()
            if license_id == "MIT":
                c.expect(first == "MIT License", "LICENSE does not hold the MIT text")

    for key in ("frameworks", "platforms"):
        c.expect(key in manifest, f"'{key}' is required here ('*' for any)")
        check_list_field(c, manifest, key, PLATFORM_OR_FRAMEWORK)

    build = manifest.get("build", {})
    include_dir = "include"
    if c.expect(isinstance(build, dict), "'build' must be an object"):
        include_dir = build.get("includeDir", "include")
        c.expect(isinstance(include_dir, str) and os.path.isdir(os.path.join(root, include_dir)),
                 f"'build.includeDir' {include_dir!r} is not a directory")
        # Without srcDir PlatformIO compiles the library's root folder when there is no src/.
        src_dir = build.get("srcDir")
        c.expect(isinstance(src_dir, str) and os.path.isdir(os.path.join(root, src_dir)),
                 "'build.srcDir' must name a directory (a header-only library has no src/)")
        flags = build.get("flags", [])
        c.expect(isinstance(flags, (str, list)), "'build.flags' must be a string or an array")

    headers = as_list(manifest.get("headers", []))
    if c.expect(isinstance(headers, list), "'headers' must be a string or an array"):
        for h in headers:
            c.expect(isinstance(h, str) and os.path.isfile(os.path.join(root, include_dir, h)),
                     f"'headers' entry {h!r} is not a file in {include_dir}/")

    export = manifest.get("export", {})
    if not c.expect(isinstance(export, dict), "'export' must be an object"):
        return include_dir, []
    include = export.get("include", [])
    exclude = export.get("exclude", [])
    for key, value in (("include", include), ("exclude", exclude)):
        c.expect(isinstance(value, list) and all(isinstance(p, str) for p in value),
                 f"'export.{key}' must be an array of strings")

    files = exported_files(root, include, exclude)
    for pattern in include:
        hit = any(matches(f, [pattern]) for f in files)
        if not hit and pattern in MAY_BE_EMPTY:
            print(f"note: export.include {pattern!r} matches no file yet")
            continue
        c.expect(hit, f"export.include {pattern!r} matches no file")
    for required in ("library.json", "README.md", "LICENSE"):
        c.expect(required in files, f"{required} is not exported")
    public = set()
    for dirpath, _, filenames in os.walk(os.path.join(root, include_dir)):
        for name in filenames:
            if name.endswith((".hpp", ".h")):
                public.add(os.path.relpath(os.path.join(dirpath, name), root).replace(os.sep, "/"))
    missing = sorted(public - set(files))
    c.expect(not missing, "public headers not exported: " + ", ".join(missing))
    leaked = [f for f in files
              if f.split("/")[0] in NOT_EXPORTED or f.split("/")[0].startswith("build")]
    c.expect(not leaked, "exported but must not be: " + ", ".join(leaked[:10]))
    return include_dir, files


def copy_export(root, files, work):
    """A scratch folder holding the exported files only, as the package would."""
    export_root = os.path.join(work, "export")
    shutil.rmtree(work, ignore_errors=True)
    for rel in files:
        dest = os.path.join(export_root, rel)
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        shutil.copy2(os.path.join(root, rel), dest)
    return export_root


def manifest_flags(manifest):
    flags = manifest.get("build", {}).get("flags", [])
    return shlex.split(flags) if isinstance(flags, str) else list(flags)


def exported_headers(include_dir, files):
    prefix = include_dir.rstrip("/") + "/"
    return [f[len(prefix):] for f in files if f.startswith(prefix) and f.endswith((".hpp", ".h"))]


# --dependency-include: include directories of the library's own dependencies (Eigen for the
# calib/ headers), which a PlatformIO project gets through lib_deps, not from this package.
DEPENDENCY_INCLUDES = []


def dependency_includes():
    return [a for d in DEPENDENCY_INCLUDES for a in ("-isystem", d)]


def run(cmd):
    print("+ " + " ".join(shlex.quote(a) for a in cmd))
    return subprocess.call(cmd)


def build_cross_consumer(c, root, manifest, include_dir, files, cxx, cross_flags, work):
    """Compiles every exported header and links the Cortex-M consumer, exported files only."""
    export_root = copy_export(root, files, work)
    flags = manifest_flags(manifest) + shlex.split(cross_flags or "")
    strict = ["-Wall", "-Wextra", "-Werror", "-fno-exceptions", "-fno-rtti", "-Os",
              "-ffunction-sections", "-fdata-sections", "-I", os.path.join(export_root, include_dir),
              *dependency_includes()]
    all_headers = os.path.join(work, "all_headers.cpp")
    with open(all_headers, "w", encoding="utf-8") as f:
        f.writelines(f'#include "{h}"\n' for h in exported_headers(include_dir, files))
    c.expect(run([cxx, *flags, *strict, "-ffreestanding", "-fsyntax-only", all_headers]) == 0,
             f"the exported headers do not compile freestanding with {cxx}")
    elf = os.path.join(work, "cortex_m_consumer.elf")
    source = os.path.join(root, "tests", "package", "consumer", "cortex_m_main.cpp")
    link = ["-Wl,--gc-sections", "--specs=nano.specs", "--specs=nosys.specs"]
    if c.expect(run([cxx, *flags, *strict, source, *link, "-o", elf]) == 0,
                f"the Cortex-M consumer does not build with {cxx} from the exported files"):
        print(f"cross consumer: linked {elf}")


def build_consumer(c, root, manifest, include_dir, files, cxx, work):
    """Compiles and runs the consumer against a copy of the exported files only."""
    export_root = copy_export(root, files, work)
    flags = manifest_flags(manifest)
    exe = os.path.join(work, "consumer")
    cmd = [cxx, *flags, "-Wall", "-Wextra", "-Werror", "-I", os.path.join(export_root, include_dir),
           *dependency_includes(), os.path.join(root, "tests", "package", "consumer", "main.cpp"),
           "-o", exe]
    print("+ " + " ".join(shlex.quote(a) for a in cmd))
    if c.expect(subprocess.call(cmd) == 0, "the consumer does not compile against the exported files"):
        c.expect(subprocess.call([exe]) == 0, "the consumer built from the exported files failed")

    # Every exported header together, so none of them needs a file the package leaves out.
    prefix = include_dir.rstrip("/") + "/"
    headers = [f[len(prefix):] for f in files if f.startswith(prefix) and f.endswith((".hpp", ".h"))]
    all_headers = os.path.join(work, "all_headers.cpp")
    with open(all_headers, "w", encoding="utf-8") as f:
        f.writelines(f'#include "{h}"\n' for h in headers)
    cmd = [cxx, *flags, "-fsyntax-only", "-Wall", "-Wextra", "-Werror",
           "-I", os.path.join(export_root, include_dir), *dependency_includes(), all_headers]
    c.expect(subprocess.call(cmd) == 0,
             f"the {len(headers)} exported headers do not compile from the exported files alone")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--root", required=True, help="repository root (holds library.json)")
    parser.add_argument("--version", required=True, help="CMake's PROJECT_VERSION")
    parser.add_argument("--cxx", help="C++ compiler for the exported-files consumer build")
    parser.add_argument("--work", help="scratch folder for the consumer build")
    parser.add_argument("--dependency-include", action="append", default=[],
                        help="include directory of a dependency (e.g. Eigen), repeatable")
    parser.add_argument("--cross-cxx", help="a bare-metal C++ cross compiler (arm-none-eabi-g++)")
    parser.add_argument("--cross-flags", help="its target flags, one string")
    args = parser.parse_args()

    c = Checker()
    DEPENDENCY_INCLUDES.extend(args.dependency_include)
    path = os.path.join(args.root, "library.json")
    try:
        with open(path, encoding="utf-8") as f:
            manifest = json.load(f, object_pairs_hook=no_duplicate_keys)
    except (OSError, ValueError) as e:
        print(f"library.json: cannot be read as JSON: {e}")
        return 1
    if not isinstance(manifest, dict):
        print("library.json: the top level must be an object")
        return 1

    include_dir, files = check_manifest(c, args.root, manifest, args.version)
    if args.cxx and not c.errors:
        build_consumer(c, args.root, manifest, include_dir, files, args.cxx,
                       args.work or os.path.join(args.root, "build", "library-json-check"))
    if args.cross_cxx and not c.errors:
        work = args.work or os.path.join(args.root, "build", "library-json-check")
        build_cross_consumer(c, args.root, manifest, include_dir, files, args.cross_cxx,
                             args.cross_flags, os.path.join(work, "cross"))

    for e in c.errors:
        print(f"library.json: {e}")
    verdict = "FAILED" if c.errors else "OK"
    print(f"library.json: {verdict} ({len(c.errors)} of {c.checks} checks failed, "
          f"{len(files)} files exported)")
    return 1 if c.errors else 0


if __name__ == "__main__":
    sys.exit(main())

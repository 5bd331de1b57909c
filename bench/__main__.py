"""``python -m bench NAME [options]``: run the benchmark or study NAME (a module of this
package); without NAME, list them with their first docstring line."""

import importlib
import os
import pkgutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
NOT_STUDIES = {"common", "study", "__main__"}


def studies():
    return sorted(m.name for m in pkgutil.iter_modules([HERE]) if m.name not in NOT_STUDIES)


def main(argv):
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip() + "\n")
        for name in studies():
            doc = (importlib.import_module(f"bench.{name}").__doc__ or "").strip().splitlines()
            print(f"  {name:18s} {doc[0] if doc else ''}")
        return 0
    name = argv[0].removesuffix(".py").replace("bench/", "")
    if name not in studies():
        print(f"bench: error: no benchmark '{argv[0]}' (python -m bench lists them)", file=sys.stderr)
        return 2
    sys.argv = [f"bench {name}"] + argv[1:]
    result = importlib.import_module(f"bench.{name}").main()
    return result if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

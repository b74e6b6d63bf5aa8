import os
import sys

# The tests run from any folder; scenario names resolve against the repository's scenarios/.
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
os.chdir(REPO)
sys.dont_write_bytecode = True

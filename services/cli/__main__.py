from services.cli import main
from services.runtime import exit_now, follow_parent

follow_parent()  # a child of `prefleet up` (or of the tests) dies with its parent
exit_now(main())  # every resource is closed by now: skip the interpreter's slow teardown

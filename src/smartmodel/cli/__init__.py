"""The one ``smart`` console app, assembled here (the upper package): smartdata's data-only sub-commands and
smartmodel's own (eval, train, calibrate, predict, show-pred, priors). Each command is a thin call into one
library function; torch is imported only inside the commands that need it."""

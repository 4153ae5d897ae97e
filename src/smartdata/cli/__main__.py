from smartmodel.cli.app import main

main()

from kinteach.cli.main import main

main()

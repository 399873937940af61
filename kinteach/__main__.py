from kinteach.cli.entry import main

main()
